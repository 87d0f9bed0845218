# HELD-OUT FAMILY, evaluation only (issue 10 section 3): an unseen sun on the training
# terrain, four times. heldout_sun_tiny.yaml (the world of luna_tiny.yaml, seed 0, and its test
# zone), each member lit by a sun of its own outside every training range. The data seed is the
# world seed (0), so the four members hold the same 200 places, rovers and camera artefacts
# (not luna_tiny's test locations: those have other ids): between members only the light differs.
# Four maps where the single held-out set has one, so a held-out row is a mean over maps, not
# one map's luck. configs/search/eval_heldout_family_tiny.yaml evaluates all three families.
# planet-nn generate --config configs/data/heldout_sun_family_tiny.yaml --out data/heldout_sun_family_tiny --workers 2
extends: configs/data/heldout_sun_tiny.yaml   # its rig, zone, sizes, artefacts; the suns drawn here
seed: 41                           # the family's draws: each member's suns
world_overrides: []                # the tiny world as it is: each member's sun comes from worlds
worlds:
  count: 4
  world_seeds: [0, 0, 0, 0]        # the training terrain, four times
  orbital_sun:                     # the map lit low from the west, as heldout_sun_tiny (15 deg from 240)
    elevation_deg: [13.0, 17.0]    # training: 20-60 deg
    azimuth_deg: [220.0, 260.0]    # training: 45-135 deg
rover_sun:                         # the rover under suns near its map's: 10-20 deg, 180-300 deg
  relative: true
  elevation_deg: [-3.0, 3.0]
  azimuth_deg: [-40.0, 40.0]
  groups: 4                        # 4 rover suns per map (2 shards each)
