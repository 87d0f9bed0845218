# v0 MatchNet, tiny, on the high-sun family with each input image standardised on its own
# (issue 10): the recipe of v0_tiny_twosun24_norm.yaml on configs/data/luna_worlds_highsun_tiny.yaml
# (the same 24 worlds, the orbital sun drawn up to 60 deg instead of 50). Beside
# v0_tiny_twosun24_norm it says what training suns up to 60 deg add.
# python train.py --config configs/model/v0_tiny_highsun24_norm.yaml --out runs/v0_highsun24_norm
# Measured: README "A sun per world, and where the light breaks".
extends: configs/model/v0_tiny_twosun24_norm.yaml   # its model and training; only the data here
data:
  root:                      # the high-sun family's 24 worlds (generate: README "Many worlds")
    - data/luna_worlds_highsun_tiny/w000
    - data/luna_worlds_highsun_tiny/w001
    - data/luna_worlds_highsun_tiny/w002
    - data/luna_worlds_highsun_tiny/w003
    - data/luna_worlds_highsun_tiny/w004
    - data/luna_worlds_highsun_tiny/w005
    - data/luna_worlds_highsun_tiny/w006
    - data/luna_worlds_highsun_tiny/w007
    - data/luna_worlds_highsun_tiny/w008
    - data/luna_worlds_highsun_tiny/w009
    - data/luna_worlds_highsun_tiny/w010
    - data/luna_worlds_highsun_tiny/w011
    - data/luna_worlds_highsun_tiny/w012
    - data/luna_worlds_highsun_tiny/w013
    - data/luna_worlds_highsun_tiny/w014
    - data/luna_worlds_highsun_tiny/w015
    - data/luna_worlds_highsun_tiny/w016
    - data/luna_worlds_highsun_tiny/w017
    - data/luna_worlds_highsun_tiny/w018
    - data/luna_worlds_highsun_tiny/w019
    - data/luna_worlds_highsun_tiny/w020
    - data/luna_worlds_highsun_tiny/w021
    - data/luna_worlds_highsun_tiny/w022
    - data/luna_worlds_highsun_tiny/w023
