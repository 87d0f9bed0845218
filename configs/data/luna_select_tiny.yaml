# The selection family (issue 10): worlds drawn the way the held-out sets are drawn, but
# not of them, for choosing between models (ensemble members, weights, checkpoints) without
# looking at a held-out set and without rewarding the training families' own light. Four
# worlds no training config renders (seeds 1500-1503), denser than any training world
# (4x-4.8x K; training 0.5x-4x, held-out 5x), each lit from an azimuth off the training band
# (150-200 deg; training 45-135, held-out 240) at 22-26 deg (training from 25, held-out at 15),
# the rover under a sun up to 2 deg higher or lower and 40 deg either side of the map's (the
# training families: 4 and 30; held-out up to 40). Only val zones: nothing here can train.
# The held-out suns (10-20 deg) stay below its lowest rover sun, 20 deg.
# planet-nn generate --config configs/data/luna_select_tiny.yaml --out data/luna_select_tiny --workers 2
seed: 15                           # the family's draws
world: configs/world/tiny.yaml     # 640 m worlds: the 120 m val zone, as the held-out sets' test zone
world_overrides: []
rig: configs/rig/tiny.yaml         # 4 views, 256 x 144 px, 90 x 50.6 deg, 2 m mast, 15 deg down
zones:
  val: 200                         # the 120 m val zone: 196 candidates at 5 m
shard_size: 25
square_m: 50.0
image_px: 224
orbital_margin_m: 50.0
location_margin_m: 25.0
random_yaw: false                  # heading known (thesis 4.3.1.1), as every tiny set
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
eval_only: false                   # for choosing, not held out; it has no train zone
worlds:
  count: 4
  seed_start: 1500                 # world seeds 1500..1503 (training: 1000-1307, held-out: 9000+)
  crater_density: [4.0, 4.8]       # x the tiny world's K
  fresh_fraction: [0.05, 0.3]      # the training families' ranges from here on
  rock_k: [0.005, 0.03]
  relief_amplitude_m: [1.0, 5.0]
  albedo_variation: [0.05, 0.25]
  orbital_sun:
    elevation_deg: [22.0, 26.0]
    azimuth_deg: [150.0, 200.0]
  orbital_psf_sigma_px: [0.3, 1.0]
  orbital_noise_sigma: [0.005, 0.02]
  orbital_bits: [8, 12]
  orbital_res_scale: [0.9, 1.15]
rover_sun:
  relative: true
  elevation_deg: [-2.0, 2.0]
  azimuth_deg: [-40.0, 40.0]
  groups: 4                        # 4 suns per val zone (2 shards each)
