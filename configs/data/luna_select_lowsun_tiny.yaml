# The selection family under a low sun (issue 10): luna_select_tiny.yaml's recipe (worlds no
# training config renders, 4x-4.8x K, orbital suns from 150-200 deg, val zones only) on four
# more worlds (seeds 1504-1507), each map lit at 13-17 deg and its rover within 3 deg and
# 40 deg of it (10-20 deg): the held-out families' elevations and rover offsets, at azimuths
# that are neither theirs (220-260 deg) nor the training band's (45-135 deg), on worlds
# that are neither theirs nor a training family's. The first selection family stops at
# 20 deg, so choosing by it alone could not see what a model does under a low sun, where
# models differ most (README "A finer input: 96 px"). For choosing only: nothing here
# trains (no train zone), and no held-out set is read.
# planet-nn generate --config configs/data/luna_select_lowsun_tiny.yaml --out data/luna_select_lowsun_tiny --workers 2
extends: configs/data/luna_select_tiny.yaml   # its world, rig, zone, sizes and ranges; the light here
seed: 16                           # the family's draws
worlds:
  seed_start: 1504                 # world seeds 1504..1507 (the first selection family: 1500-1503)
  orbital_sun:
    elevation_deg: [13.0, 17.0]    # the held-out families' map suns (training: from 25 deg)
    azimuth_deg: [150.0, 200.0]    # as luna_select_tiny (training: 45-135, held-out: 220-260)
rover_sun:
  relative: true
  elevation_deg: [-3.0, 3.0]       # 10-20 deg, as the held-out families' rovers
  azimuth_deg: [-40.0, 40.0]
  groups: 4                        # 4 suns per val zone (2 shards each)
