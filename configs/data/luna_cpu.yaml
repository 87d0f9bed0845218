# The thesis's zones on 2 CPU cores (issue 11): the 3.35 km world of
# configs/world/thesis_zones.yaml (2.05 km train, 1.05 km val, 1.05 km test), the tiny rig,
# tens of thousands of train locations. Rover terrain is shaded per 100 m block (peak memory
# does not grow with the zone); the near layer is 0.1 m, not 0.05 m (see world_overrides).
# Background job with resume: scripts/generate_luna_cpu.sh (docs/design.md "Generation memory").
seed: 0
world: configs/world/thesis_zones.yaml
world_overrides:
  # 0.1 m near field: a quarter of the pixels to shade per block. The tiny rig's nearest
  # ground pixel (2.4 m ahead) is about 0.03 m, so the bottom rows of a view are softer; the
  # top-down v0 input (0.223 m/px) and everything past ~5 m are unaffected.
  - rover.near_res_m=0.1
rig: configs/rig/tiny.yaml
zones:
  train: 20000
  val: 500
  test: 300
shard_size: 50
square_m: 50.0
image_px: 224
orbital_margin_m: 50.0
location_margin_m: 25.0
random_yaw: false                  # heading known (thesis 4.3.1.1): views always face north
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
rover_blocks: {side_m: 100, far_side_m: 400}  # one far layer per 4 x 4 blocks
device: cpu
