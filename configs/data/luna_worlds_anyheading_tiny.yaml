# Training family, rovers at any heading: the one-sun family's first 16 worlds (seeds
# 1200-1215: the same terrain, sensors, sun and places, since a location's stream draws x and y
# before the heading) with each rover turned to a heading drawn from 0-360 deg. Every other
# training set faces its rovers north, and a model trained so loses half its R@1 on rovers
# turned anywhere (README, "Rovers that do not face north"); this family shows the model the
# camera square at every angle.
# Held-out sets (never train on them): configs/data/heldout_*_tiny.yaml.
extends: configs/data/luna_worlds_onesun_tiny.yaml
random_yaw: true                   # heading uniform in [0, 360) deg, known: the query is still north up
worlds:
  count: 16                        # w000-w015 of the one-sun family (8 at first: raising it keeps them)
