# HELD-OUT FAMILY, evaluation only (issue 10 section 3): four unseen worlds under a
# training sun, as heldout_world_tiny: world seeds 9010-9013 (training: 0 and 1000-1999) with
# 5x-6x the equilibrium crater density (training: 0.5x-4x); the other terrain and sensor
# values from the training families' ranges; the thesis sun (30 deg from 90 deg) for map and
# rover.
# Four maps where the single held-out set has one, so a held-out row is a mean over maps, not
# one map's luck. configs/search/eval_heldout_family_tiny.yaml evaluates all three families.
# planet-nn generate --config configs/data/heldout_world_family_tiny.yaml --out data/heldout_world_family_tiny --workers 2
seed: 42                           # the family's draws
world: configs/world/tiny.yaml
world_overrides: []
rig: configs/rig/tiny.yaml         # 4 views, 256 x 144 px, 90 x 50.6 deg, 2 m mast, 15 deg down
zones:
  test: 200                        # the 120 m test zone: 196 candidates at 5 m
shard_size: 25                     # locations per shard file
square_m: 50.0                     # top-down and orbital crop side, metres
image_px: 224                      # 0.223 m/px, the thesis's v0 input
orbital_margin_m: 50.0
location_margin_m: 25.0            # the whole 50 m square stays inside the zone
random_yaw: false                  # heading known and fixed (thesis 4.3.1.1): views always face north
twin_dem_res_m: 1.0                # orbital DTM resolution (thesis: 1 m/px)
twin_supersample: 1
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
eval_only: true                    # evaluation only: trainers refuse this data
worlds:
  count: 4
  seed_start: 9010                 # world seeds 9010..9013
  crater_density: [5.0, 6.0]       # x the tiny world's K (training: 0.5x-4x; heldout_world_tiny: 5x)
  fresh_fraction: [0.05, 0.3]      # the training families' ranges: only seed and density are new
  rock_k: [0.005, 0.03]
  relief_amplitude_m: [1.0, 5.0]
  albedo_variation: [0.05, 0.25]
  orbital_psf_sigma_px: [0.3, 1.0]
  orbital_noise_sigma: [0.005, 0.02]
  orbital_bits: [8, 12]
  orbital_res_scale: [0.9, 1.15]
  orbital_sun:                     # the thesis sun, map and rover alike (no rover_sun)
    elevation_deg: [30.0, 30.0]
    azimuth_deg: [90.0, 90.0]
