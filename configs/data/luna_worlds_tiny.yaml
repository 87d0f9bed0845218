# A family of small training worlds (issue 10): every world, sun and orbital sensor drawn
# from the ranges below; each world is a member dataset (w000, w001, ...) of a suite with
# suite.json (planet_nn.data.suite). Sized for 2 CPU cores (see README "Measured"): 40
# locations per world, too few to train on alone (luna_worlds_big_tiny.yaml has 300).
# Held-out sets (never train on them): configs/data/heldout_*_tiny.yaml; their seeds,
# crater densities and suns lie outside these ranges (tests/test_data_worlds.py checks it).
seed: 0                            # the family's draws; member i's data seed is its world seed
world: configs/world/tiny.yaml
world_overrides:                   # small worlds: one 120 m train zone and a 60 m val zone
  - size_m=320.0
  - zones.train_m=120.0
  - zones.val_m=60.0
  - zones.test_m=60.0
rig: configs/rig/tiny.yaml
zones:
  train: 32
  val: 8
shard_size: 8
square_m: 50.0
image_px: 224
orbital_margin_m: 50.0
location_margin_m: 25.0
random_yaw: false                  # heading known (thesis 4.3.1.1), as luna_tiny
twin_dem_res_m: 1.0
twin_supersample: 1
twin_far_margin_m: 300.0
twin_far_res_m: 1.0
twin_batch: 16
render: {}
artefacts:                         # rover views, drawn per location
  noise: {probability: 1.0}
  vignetting: {probability: 0.5}
  blur: {probability: 0.3}
  exposure: {probability: 0.5}
reproject: {}
device: cpu
eval_only: false
rover_sun:                         # the rover's sun, drawn per group of shards in each zone
  elevation_deg: [25.0, 60.0]
  azimuth_deg: [45.0, 135.0]
  groups: 2
worlds:
  count: 8                         # raise it to add worlds to a made suite (members stay)
  seed_start: 1000                 # world seeds 1000..1007 (held-out worlds use 9000+)
  crater_density: [0.5, 4.0]       # x the tiny world's K = 10^-1.1 (mare equilibrium)
  fresh_fraction: [0.05, 0.3]
  rock_k: [0.005, 0.03]
  relief_amplitude_m: [1.0, 5.0]
  albedo_variation: [0.05, 0.25]
  orbital_sun:                     # the orbital map's sun, one per world
    elevation_deg: [25.0, 60.0]
    azimuth_deg: [45.0, 135.0]
  orbital_psf_sigma_px: [0.3, 1.0]
  orbital_noise_sigma: [0.005, 0.02]
  orbital_bits: [8, 12]
  orbital_res_scale: [0.9, 1.15]   # the orbital sensor's pixel / the map's pixel
