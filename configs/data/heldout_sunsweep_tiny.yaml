# HELD-OUT, evaluation only (issue 10 section 3): where the light breaks a model. Four unseen
# worlds (seeds 9100-9103, the tiny world's crater density), each lit from the east (90 deg,
# the one-sun family's azimuth) at its own elevation (w000-w003: 28.8, 53.2, 36.6, 13.5 deg),
# the rover under the map's sun: a slice by sun elevation with the azimuth, the rover/orbiter
# mismatch and the crater density held at values a training family has seen.
seed: 36                           # the family's draws (the elevations above)
world: configs/world/tiny.yaml
world_overrides: []
rig: configs/rig/tiny.yaml         # 4 views, 256 x 144 px, 90 x 50.6 deg, 2 m mast, 15 deg down
zones:
  test: 200                        # the 120 m test zone: 196 candidates at 5 m
shard_size: 25                     # locations per shard file
square_m: 50.0                     # top-down and orbital crop side, metres
image_px: 224                      # 0.223 m/px, the thesis's v0 input
orbital_margin_m: 50.0
location_margin_m: 25.0            # the whole 50 m square stays inside the zone
random_yaw: false                  # heading known and fixed (thesis 4.3.1.1): views always face north
twin_dem_res_m: 1.0                # orbital DTM resolution (thesis: 1 m/px)
twin_supersample: 1                # the world evaluated at 1 m already drops what a 1 m DTM cannot resolve
twin_far_margin_m: 300.0
twin_far_res_m: 1.0
twin_batch: 16
render: {}
artefacts:                         # rover views only (thesis 2.2.4), for domain randomisation
  noise: {probability: 1.0}
  vignetting: {probability: 0.5}
  blur: {probability: 0.3}
  exposure: {probability: 0.5}
reproject: {}
device: cpu
eval_only: true                    # evaluation only: trainers refuse this data
worlds:                            # 4 unseen worlds (the tiny world's crater density, 1x K), one sun each
  count: 4
  seed_start: 9100                 # world seeds 9100..9103 (training: 1000-1307)
  orbital_sun:                     # from the east, as the one-sun family; the elevation swept:
    elevation_deg: [10.0, 60.0]    # family seed 36 draws 28.8, 53.2, 36.6, 13.5 deg for w000-w003
    azimuth_deg: [90.0, 90.0]
