# The wide-offset training family (issue 10): the two-sun family (luna_worlds_twosun_tiny.yaml:
# the same 24 worlds, seeds 1200-1223, each under its own orbital sun of 25-50 deg from
# 45-135 deg) with the rover's sun drawn up to 45 deg either side of its map's instead of 30.
# Why: the selection families' rover-sun offset slice (sets evaluations, table 3) shows the
# model's R@1 falling for rover suns 30-40 deg from the map's, the edge of what training drew.
# The elevations stay the two-sun family's (rover within 4 deg of its map, 21 deg at the
# lowest), so the held-out suns (10-20 deg) stay outside every training sun.
# Held-out sets (never train on them): configs/data/heldout_*_tiny.yaml.
# planet-nn generate --config configs/data/luna_worlds_wideoffset_tiny.yaml --out data/luna_worlds_wideoffset_tiny --workers 2
extends: configs/data/luna_worlds_twosun_tiny.yaml   # its worlds, suns and sizes; only the rover's azimuth here
rover_sun:
  azimuth_deg: [-45.0, 45.0]       # the two-sun family: -30 to 30
