# The high-sun training family (issue 10): luna_worlds_twosun_tiny.yaml (the one-sun family's
# 24 worlds, seeds 1200-1223: the same terrain, sensors and locations) with the orbital sun
# drawn up to 60 deg instead of 50, the rover within 4 deg / 30 deg of it as there. Trained at
# 30 deg or at 25-50 deg, v0 is no better than random at 53-55 deg (README "A sun per world,
# and where the light breaks"); this family puts those suns in training. Lowest rover sun
# 21 deg: the held-out suns (10-20 deg) stay outside it.
# Held-out sets (never train on them): configs/data/heldout_*_tiny.yaml.
extends: configs/data/luna_worlds_twosun_tiny.yaml   # its worlds and rover suns; only the elevation here
worlds:
  orbital_sun:
    elevation_deg: [25.0, 60.0]
    azimuth_deg: [45.0, 135.0]
