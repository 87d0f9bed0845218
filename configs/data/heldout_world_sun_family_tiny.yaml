# HELD-OUT FAMILY, evaluation only (issue 10 section 3): four unseen worlds under
# unseen suns, as heldout_world_sun_tiny: world seeds 9020-9023 with 5x-6x the equilibrium
# crater density, the other terrain and sensor values from the training ranges, each map lit
# by a sun of its own at 13-17 deg from 220-260 deg and its rover under suns of 10-20 deg
# (training: 25-60 deg from 45-135 deg).
# Four maps where the single held-out set has one, so a held-out row is a mean over maps, not
# one map's luck. configs/search/eval_heldout_family_tiny.yaml evaluates all three families.
# planet-nn generate --config configs/data/heldout_world_sun_family_tiny.yaml --out data/heldout_world_sun_family_tiny --workers 2
extends: configs/data/heldout_world_family_tiny.yaml   # its ranges; other worlds, the sun family's suns
seed: 43                           # the family's draws
worlds:
  seed_start: 9020                 # world seeds 9020..9023
  orbital_sun:                     # the map lit low from the west, as heldout_sun_tiny (15 deg from 240)
    elevation_deg: [13.0, 17.0]    # training: 20-60 deg
    azimuth_deg: [220.0, 260.0]    # training: 45-135 deg
rover_sun:                         # the rover under suns near its map's: 10-20 deg, 180-300 deg
  relative: true
  elevation_deg: [-3.0, 3.0]
  azimuth_deg: [-40.0, 40.0]
  groups: 4                        # 4 rover suns per map (2 shards each)
