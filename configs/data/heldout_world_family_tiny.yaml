# HELD-OUT FAMILY, evaluation only (issue 10 section 3): four unseen worlds under a
# training sun, as heldout_world_tiny: world seeds 9010-9013 (training: 0 and 1000-1999) with
# 5x-6x the equilibrium crater density (training: 0.5x-4x); the other terrain and sensor
# values from the training families' ranges; the thesis sun (30 deg from 90 deg) for map and
# rover.
# Four maps where the single held-out set has one, so a held-out row is a mean over maps, not
# one map's luck. configs/search/eval_heldout_family_tiny.yaml evaluates all three families.
# planet-nn generate --config configs/data/heldout_world_family_tiny.yaml --out data/heldout_world_family_tiny --workers 2
extends: configs/data/heldout_world_tiny.yaml   # its rig, zone, sizes, artefacts; the worlds drawn here
seed: 42                           # the family's draws
world_overrides: []                # seed and crater density come from worlds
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
