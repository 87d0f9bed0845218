# HELD-OUT FAMILY, evaluation only (issue 10 section 3): four unseen worlds under
# unseen suns, as heldout_world_sun_tiny: world seeds 9020-9023 with 5x-6x the equilibrium
# crater density, the other terrain and sensor values from the training ranges, each map lit
# by a sun of its own at 13-17 deg from 220-260 deg and its rover under suns of 10-20 deg
# (training: 25-60 deg from 45-135 deg).
# Four maps where the single held-out set has one, so a held-out row is a mean over maps, not
# one map's luck. configs/search/eval_heldout_family_tiny.yaml evaluates all three families.
# planet-nn generate --config configs/data/heldout_world_sun_family_tiny.yaml --out data/heldout_world_sun_family_tiny --workers 2
seed: 43                           # the family's draws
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
  seed_start: 9020                 # world seeds 9020..9023
  crater_density: [5.0, 6.0]       # x the tiny world's K (training: 0.5x-4x; heldout_world_tiny: 5x)
  fresh_fraction: [0.05, 0.3]      # the training families' ranges: only seed and density are new
  rock_k: [0.005, 0.03]
  relief_amplitude_m: [1.0, 5.0]
  albedo_variation: [0.05, 0.25]
  orbital_psf_sigma_px: [0.3, 1.0]
  orbital_noise_sigma: [0.005, 0.02]
  orbital_bits: [8, 12]
  orbital_res_scale: [0.9, 1.15]
  orbital_sun:                     # the map lit low from the west, as heldout_sun_tiny (15 deg from 240)
    elevation_deg: [13.0, 17.0]    # training: 20-60 deg
    azimuth_deg: [220.0, 260.0]    # training: 45-135 deg
rover_sun:                         # the rover under suns near its map's: 10-20 deg, 180-300 deg
  relative: true
  elevation_deg: [-3.0, 3.0]
  azimuth_deg: [-40.0, 40.0]
  groups: 4                        # 4 rover suns per map (2 shards each)
