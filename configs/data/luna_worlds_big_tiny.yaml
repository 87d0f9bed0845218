# The training family with many locations per world (issue 10): 10 small worlds drawn
# from the same ranges as luna_worlds_tiny.yaml (other worlds: seeds 1100-1109, family
# seed 1), each with 280 train and 24 val locations in its 120 m / 60 m zones. A world's
# fixed cost (orbital map, twin, 0.05 m rover terrain) is paid once for 300 locations.
# Held-out sets (never train on them): configs/data/heldout_*_tiny.yaml.
seed: 1                            # the family's draws; member i's data seed is its world seed
world: configs/world/tiny.yaml
world_overrides:                   # small worlds: one 120 m train zone and a 60 m val zone
  - size_m=320.0
  - zones.train_m=120.0
  - zones.val_m=60.0
  - zones.test_m=60.0
rig: configs/rig/tiny.yaml
zones:
  train: 280
  val: 24
shard_size: 20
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
  groups: 4                        # 4 rover suns per zone (the val zone's 2 shards: 2 suns)
worlds:
  count: 10                        # raise it to add worlds to a made suite (members stay)
  seed_start: 1100                 # world seeds 1100..1109 (held-out worlds use 9000+)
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
