# HELD-OUT, evaluation only (issue 10 section 3): an unseen world under a training sun.
# World seed 9001 (training worlds: 0 and 1000-1999) with 5x the equilibrium crater
# density (training: 0.5x-4x); the thesis sun (30 deg from 90 deg) for map and rover.
seed: 9001
world: configs/world/tiny.yaml
world_overrides:
  - seed=9001
  - craters.K=0.397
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
rover_sun: null                    # the rover sees the orbital map's sun
