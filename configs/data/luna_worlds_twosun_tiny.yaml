# The two-sun training family (issue 10): the one-sun family's first 24 worlds
# (luna_worlds_onesun_tiny.yaml: the same seeds 1200-1223, family seed 2 and ranges, so the
# same terrain, sensors and locations, byte for byte apart from the light), each under its
# own orbital sun (25-50 deg elevation, from 45-135 deg: the band sun alignment turns every map
# into, search/sun_align.py), and the rover under a sun near it, drawn per sun group: up to
# 4 deg higher or lower and 30 deg either side (the orbiter and the rover see a place at
# different times of a lunar day). Trained with world batches, a batch's orbital crops share
# one sun, so the rover's sun cannot tell the positive from the negatives. Lowest rover sun 21 deg: the held-out
# suns (10-20 deg) stay outside it.
# Held-out sets (never train on them): configs/data/heldout_*_tiny.yaml.
seed: 2                            # the family's draws; member i's data seed is its world seed
world: configs/world/tiny.yaml
world_overrides:                   # small worlds: one 160 m train zone and an 80 m val zone
  - size_m=380.0
  - zones.train_m=160.0
  - zones.val_m=80.0
  - zones.test_m=60.0
rig: configs/rig/tiny.yaml
zones:
  train: 400
  val: 32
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
rover_sun:                         # the rover's sun: offsets from its world's orbital sun
  relative: true
  elevation_deg: [-4.0, 4.0]
  azimuth_deg: [-30.0, 30.0]
  groups: 4                        # 4 suns per train zone (5 shards each), 2 in the val zone
worlds:
  count: 24                        # raise it to add worlds to a made suite (members stay)
  seed_start: 1200                 # world seeds 1200..1223, as the one-sun family's w000-w023
  crater_density: [0.5, 4.0]       # x the tiny world's K = 10^-1.1 (mare equilibrium)
  fresh_fraction: [0.05, 0.3]
  rock_k: [0.005, 0.03]
  relief_amplitude_m: [1.0, 5.0]
  albedo_variation: [0.05, 0.25]
  orbital_sun:                     # one sun per world
    elevation_deg: [25.0, 50.0]
    azimuth_deg: [45.0, 135.0]
  orbital_psf_sigma_px: [0.3, 1.0]
  orbital_noise_sigma: [0.005, 0.02]
  orbital_bits: [8, 12]
  orbital_res_scale: [0.9, 1.15]   # the orbital sensor's pixel / the map's pixel
