# v0 MatchNet, tiny, trained on the two-sun family (issue 10): the recipe of v0_tiny_worlds24.yaml
# (every batch from one world, 12,000 steps, best.pt chosen by the search over the training
# worlds' val zones) on the same 24 worlds under a sun per world and a rover sun near it
# (configs/data/luna_worlds_twosun_tiny.yaml). Only the light differs from v0_tiny_worlds24.
# python train.py --config configs/model/v0_tiny_twosun24.yaml --out runs/v0_twosun24
# Measured: README "A sun per world, and where the light breaks".
extends: configs/model/v0_tiny_worlds24.yaml   # its model and training; only the data here
data:
  root:                      # the two-sun family's 24 worlds (generate: README "Many worlds")
    - data/luna_worlds_twosun_tiny/w000
    - data/luna_worlds_twosun_tiny/w001
    - data/luna_worlds_twosun_tiny/w002
    - data/luna_worlds_twosun_tiny/w003
    - data/luna_worlds_twosun_tiny/w004
    - data/luna_worlds_twosun_tiny/w005
    - data/luna_worlds_twosun_tiny/w006
    - data/luna_worlds_twosun_tiny/w007
    - data/luna_worlds_twosun_tiny/w008
    - data/luna_worlds_twosun_tiny/w009
    - data/luna_worlds_twosun_tiny/w010
    - data/luna_worlds_twosun_tiny/w011
    - data/luna_worlds_twosun_tiny/w012
    - data/luna_worlds_twosun_tiny/w013
    - data/luna_worlds_twosun_tiny/w014
    - data/luna_worlds_twosun_tiny/w015
    - data/luna_worlds_twosun_tiny/w016
    - data/luna_worlds_twosun_tiny/w017
    - data/luna_worlds_twosun_tiny/w018
    - data/luna_worlds_twosun_tiny/w019
    - data/luna_worlds_twosun_tiny/w020
    - data/luna_worlds_twosun_tiny/w021
    - data/luna_worlds_twosun_tiny/w022
    - data/luna_worlds_twosun_tiny/w023
