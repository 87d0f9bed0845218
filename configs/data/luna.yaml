# LUNA at thesis size (tables 4.1, 4.2): 606,000 locations split 0.93 / 0.05 / 0.02 over
# the 2.05 km / 1.05 km / 1.05 km zones of the 8 km thesis world. Meant for a GPU
# (device: cuda) and many machines: planet-nn generate ... --shard K/N on each.
# Disk: about (4 + 4) views of 1920 x 1080 + two 224 px squares per location, ~16.6 MB,
# so ~10 TB in all, as the thesis's LUNA. Use rig=configs/rig/tiny.yaml for a smaller copy.
# LUNA2 (table 4.4, 200,000 / 5,000 / 5,000) is this file with zones overridden, e.g.
#   zones='{train: 200000, val: 5000, test: 5000}'
seed: 0
world: configs/world/thesis.yaml
world_overrides: []
rig: configs/rig/thesis.yaml       # 4 views of 1920 x 1080 px, as the thesis
zones:
  train: 562000
  val: 30000
  test: 14000
shard_size: 200
square_m: 50.0
image_px: 224                      # 0.223 m/px orbital map, the v0 input size
orbital_margin_m: 50.0
location_margin_m: 25.0
random_yaw: true
twin_dem_res_m: 1.0
twin_supersample: 4
twin_far_margin_m: 1000.0
twin_far_res_m: 1.0
twin_batch: 32
render: {}
artefacts:
  noise: {probability: 1.0}
  vignetting: {probability: 0.5}
  blur: {probability: 0.3}
  exposure: {probability: 0.5}
reproject: {}
# Rover terrain per 100 m block, a far layer per 400 m square, twin views from a 100 m window
# per block (docs/design.md "Generation memory", "Twin windows"): the whole-zone 0.05 m layer of
# the 2.05 km train zone would be 1.7 Gpx (~50 GB of fields); one block is 10.8 Mpx plus a
# 5.8 Mpx far square: 1.04 GB peak on a CPU, 13.9 s on 2 cores (bench/block_cost.py).
rover_blocks: {side_m: 100, far_side_m: 400, twin_overlap_m: 100}
device: cuda
