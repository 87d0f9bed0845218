# The v0_tiny_worlds recipe (8 worlds, one sun, world batches, 4,000 steps) on the same 8
# worlds with each rover at its own heading (configs/data/luna_worlds_anyheading_tiny.yaml):
# the one change is the camera square's angle in the query. Against models/v0_tiny_worlds
# (the same recipe on rovers facing north): README "Rovers that do not face north".
extends: configs/model/v0_tiny_worlds.yaml
data:
  root:
    - data/luna_worlds_anyheading_tiny/w000
    - data/luna_worlds_anyheading_tiny/w001
    - data/luna_worlds_anyheading_tiny/w002
    - data/luna_worlds_anyheading_tiny/w003
    - data/luna_worlds_anyheading_tiny/w004
    - data/luna_worlds_anyheading_tiny/w005
    - data/luna_worlds_anyheading_tiny/w006
    - data/luna_worlds_anyheading_tiny/w007
