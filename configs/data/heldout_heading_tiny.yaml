# HELD-OUT, evaluation only: rovers that do not face north. luna_tiny.yaml's world, sun and
# test zone, 200 places of its own (location ids start at 0 here, so the streams differ from
# luna_tiny's test ids), each rover turned to a heading drawn from 0-360 deg. Every training
# set keeps the thesis's fixed heading (views facing north), so there the query's camera square
# and seams always lie along the image axes; here they turn with the rover (README, "Rovers that
# do not face north").
seed: 0
world: configs/world/tiny.yaml
world_overrides: []
rig: configs/rig/tiny.yaml         # 4 views, 256 x 144 px, 90 x 50.6 deg, 2 m mast, 15 deg down
zones:
  test: 200                        # the 120 m test zone: 196 candidates at 5 m
shard_size: 50                     # as luna_tiny's test zone: the same locations per shard
square_m: 50.0                     # top-down and orbital crop side, metres
image_px: 224                      # 0.223 m/px, the thesis's v0 input
orbital_margin_m: 50.0
location_margin_m: 25.0            # the whole 50 m square stays inside the zone
random_yaw: true                   # heading uniform in [0, 360) deg and known: the query is still north up
twin_dem_res_m: 1.0                # orbital DTM resolution (thesis: 1 m/px)
twin_supersample: 1
twin_far_margin_m: 300.0
twin_far_res_m: 1.0
twin_batch: 16
render: {}
artefacts:                         # rover views only (thesis 2.2.4), as luna_tiny's
  noise: {probability: 1.0}
  vignetting: {probability: 0.5}
  blur: {probability: 0.3}
  exposure: {probability: 0.5}
reproject: {}
device: cpu
eval_only: true                    # evaluation only: trainers refuse this data
