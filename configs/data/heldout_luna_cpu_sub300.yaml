# HELD-OUT, evaluation only (issue 11 section 3): the thesis's 300 m sub-region with its 50 queries.
# luna_cpu.yaml's world, rig, sun and sensor; 50 locations drawn in the centred 300 m square
# of its 1.05 km test zone (location_square_m), where luna_cpu's own 300 test locations leave
# only 18. The zone's orbital map is the whole zone, as luna_cpu's. Never used for training.
# planet-nn generate --config configs/data/heldout_luna_cpu_sub300.yaml --out data/heldout_luna_cpu_sub300
# python evaluate.py --config configs/search/eval_cpu_sub300.yaml --onnx models/<model>
seed: 300
world: configs/world/thesis_zones.yaml
world_overrides:
  - rover.near_res_m=0.1             # as luna_cpu.yaml
rig: configs/rig/tiny.yaml
zones:
  test: 50
shard_size: 25
square_m: 50.0
image_px: 224
orbital_margin_m: 50.0
location_margin_m: 25.0              # each location's 50 m window lies inside the 300 m square
location_square_m: 300.0
random_yaw: false
twin_dem_res_m: 1.0
twin_supersample: 1
twin_far_margin_m: 300.0
twin_far_res_m: 1.0
twin_batch: 16
render: {}
artefacts:
  noise: {probability: 1.0}
  vignetting: {probability: 0.5}
  blur: {probability: 0.3}
  exposure: {probability: 0.5}
reproject: {}
rover_blocks: {side_m: 100, far_side_m: 400}
device: cpu
eval_only: true
