# HELD-OUT FAMILY, evaluation only (issue 10 section 3): an unseen sun on the training
# terrain, four times. The world of luna_tiny.yaml (seed 0) and its test zone, as
# heldout_sun_tiny, each member lit by a sun of its own outside every training range. The data
# seed is the world seed (0), so the four members hold the same 200 places, rovers and camera
# artefacts (not luna_tiny's test locations: those have other ids): between members only the
# light differs.
# Four maps where the single held-out set has one, so a held-out row is a mean over maps, not
# one map's luck. configs/search/eval_heldout_family_tiny.yaml evaluates all three families.
# planet-nn generate --config configs/data/heldout_sun_family_tiny.yaml --out data/heldout_sun_family_tiny --workers 2
seed: 41                           # the family's draws: each member's suns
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
twin_supersample: 1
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
worlds:
  count: 4
  world_seeds: [0, 0, 0, 0]        # the training terrain, four times
  orbital_sun:                     # the map lit low from the west, as heldout_sun_tiny (15 deg from 240)
    elevation_deg: [13.0, 17.0]    # training: 20-60 deg
    azimuth_deg: [220.0, 260.0]    # training: 45-135 deg
rover_sun:                         # the rover under suns near its map's: 10-20 deg, 180-300 deg
  relative: true
  elevation_deg: [-3.0, 3.0]
  azimuth_deg: [-40.0, 40.0]
  groups: 4                        # 4 rover suns per map (2 shards each)
