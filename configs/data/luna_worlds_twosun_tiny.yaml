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
extends: configs/data/luna_worlds_onesun_tiny.yaml   # its seeds, ranges and sizes; only the light here
worlds:
  count: 24                        # world seeds 1200..1223, as the one-sun family's w000-w023
  orbital_sun:                     # one sun per world
    elevation_deg: [25.0, 50.0]
    azimuth_deg: [45.0, 135.0]
rover_sun:                         # the rover's sun: offsets from its world's orbital sun
  relative: true
  elevation_deg: [-4.0, 4.0]
  azimuth_deg: [-30.0, 30.0]
  groups: 4                        # 4 suns per train zone (5 shards each), 2 in the val zone
