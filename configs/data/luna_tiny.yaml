# LUNA-style dataset on the tiny world, sized for 2 CPU cores.
# Measured here (bench/generate.py, 24 locations, cold terrain tile cache): 0.83 locations/s
# with 1 worker and 1.17 with 2 on a quiet machine (0.3 / 0.5 when all cores are busy), so
# the 800 locations below take about 12 minutes with --workers 2. Thesis proportions are in
# luna.yaml; here the small zones get more than their share so validation and testing have
# enough locations to mean something.
seed: 0
world: configs/world/tiny.yaml     # world config (zones train / val / test)
world_overrides: []
rig: configs/rig/tiny.yaml         # 4 views, 256 x 144 px, 90 x 50.6 deg, 2 m mast, 15 deg down
zones:
  train: 3000
  val: 200
  test: 200
shard_size: 50                     # locations per shard file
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
