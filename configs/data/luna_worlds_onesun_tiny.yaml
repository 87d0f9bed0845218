# The one-sun training family (issue 10): 48 small worlds drawn from the ranges of
# luna_worlds_big_tiny.yaml (other worlds: seeds 1200-1247, family seed 2), lit
# by ONE sun for the orbital map and the rover alike (30 deg from azimuth 90 deg, the
# thesis setting of luna_tiny). It separates what terrain variety teaches from what a
# second sun takes away. Larger zones than the big family (160 m train: a 120 m zone was
# learnt by heart; an 80 m val zone gives its locations a 30 m box, not 10 m). It had 8
# worlds first, then 24; those stay byte for byte (a suite only grows), and the models trained
# on them (v0_tiny_worlds.yaml, v1_tiny.yaml, v0_tiny_worlds24.yaml) name them member by member.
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
worlds:
  count: 48                        # raise it to add worlds to a made suite (members stay)
  seed_start: 1200                 # world seeds 1200..1247 (held-out worlds use 9000+)
  crater_density: [0.5, 4.0]       # x the tiny world's K = 10^-1.1 (mare equilibrium)
  fresh_fraction: [0.05, 0.3]
  rock_k: [0.005, 0.03]
  relief_amplitude_m: [1.0, 5.0]
  albedo_variation: [0.05, 0.25]
  orbital_sun:                     # one sun for every world, and (no rover_sun) for the rover too
    elevation_deg: [30.0, 30.0]
    azimuth_deg: [90.0, 90.0]
  orbital_psf_sigma_px: [0.3, 1.0]
  orbital_noise_sigma: [0.005, 0.02]
  orbital_bits: [8, 12]
  orbital_res_scale: [0.9, 1.15]   # the orbital sensor's pixel / the map's pixel
