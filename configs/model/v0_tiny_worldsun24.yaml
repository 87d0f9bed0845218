# v0 MatchNet, tiny, trained on the sun-per-world family (issue 10), the control of
# v0_tiny_twosun24.yaml: the same recipe, worlds and orbital suns, the rover under its map's sun
# (configs/data/luna_worlds_worldsun_tiny.yaml).
# python train.py --config configs/model/v0_tiny_worldsun24.yaml --out runs/v0_worldsun24
# Measured: README "A sun per world, and where the light breaks".
extends: configs/model/v0_tiny_twosun24.yaml   # its model and training; only the data here
data:
  root:                      # the sun-per-world family's 24 worlds (generate: README "Many worlds")
    - data/luna_worlds_worldsun_tiny/w000
    - data/luna_worlds_worldsun_tiny/w001
    - data/luna_worlds_worldsun_tiny/w002
    - data/luna_worlds_worldsun_tiny/w003
    - data/luna_worlds_worldsun_tiny/w004
    - data/luna_worlds_worldsun_tiny/w005
    - data/luna_worlds_worldsun_tiny/w006
    - data/luna_worlds_worldsun_tiny/w007
    - data/luna_worlds_worldsun_tiny/w008
    - data/luna_worlds_worldsun_tiny/w009
    - data/luna_worlds_worldsun_tiny/w010
    - data/luna_worlds_worldsun_tiny/w011
    - data/luna_worlds_worldsun_tiny/w012
    - data/luna_worlds_worldsun_tiny/w013
    - data/luna_worlds_worldsun_tiny/w014
    - data/luna_worlds_worldsun_tiny/w015
    - data/luna_worlds_worldsun_tiny/w016
    - data/luna_worlds_worldsun_tiny/w017
    - data/luna_worlds_worldsun_tiny/w018
    - data/luna_worlds_worldsun_tiny/w019
    - data/luna_worlds_worldsun_tiny/w020
    - data/luna_worlds_worldsun_tiny/w021
    - data/luna_worlds_worldsun_tiny/w022
    - data/luna_worlds_worldsun_tiny/w023
