# The sun-per-world training family (issue 10), the control of luna_worlds_twosun_tiny.yaml:
# the same 24 worlds (seeds 1200-1223 of the one-sun family: the same terrain, sensors and
# locations) under the same orbital sun per world (25-50 deg from 45-135 deg, drawn from the
# same stream), and the rover under that very sun. Beside the one-sun and two-sun families it
# separates what shadows of other lengths and directions teach from what a rover lit
# differently from its map teaches.
# Held-out sets (never train on them): configs/data/heldout_*_tiny.yaml.
extends: configs/data/luna_worlds_twosun_tiny.yaml   # its worlds and orbital suns
rover_sun: null                    # the rover under its map's sun
