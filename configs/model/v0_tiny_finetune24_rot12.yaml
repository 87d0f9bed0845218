# The default trained on from its own export with the paired turns (v0_tiny_finetune_rot12.yaml's
# recipe) on half the default's data instead of 8 worlds: the one-sun family's first 16 worlds
# and the two-sun family's first 8 (the same terrain as one-sun w000-w007 under a sun of their
# own), so both of the default's light families are in it; 3,000 steps.
# planet-nn generate --config configs/data/luna_worlds_onesun_tiny.yaml --out data/luna_worlds_onesun_tiny --workers 2 worlds.count=16
# planet-nn generate --config configs/data/luna_worlds_twosun_tiny.yaml --out data/luna_worlds_twosun_tiny --workers 2 worlds.count=8
# python train.py --config configs/model/v0_tiny_finetune24_rot12.yaml --out runs/finetune24_rot12   # seed=1: _s1
extends: configs/model/v0_tiny_finetune_rot12.yaml
train:
  steps: 3000
data:
  root:
    - data/luna_worlds_onesun_tiny/w000
    - data/luna_worlds_onesun_tiny/w001
    - data/luna_worlds_onesun_tiny/w002
    - data/luna_worlds_onesun_tiny/w003
    - data/luna_worlds_onesun_tiny/w004
    - data/luna_worlds_onesun_tiny/w005
    - data/luna_worlds_onesun_tiny/w006
    - data/luna_worlds_onesun_tiny/w007
    - data/luna_worlds_onesun_tiny/w008
    - data/luna_worlds_onesun_tiny/w009
    - data/luna_worlds_onesun_tiny/w010
    - data/luna_worlds_onesun_tiny/w011
    - data/luna_worlds_onesun_tiny/w012
    - data/luna_worlds_onesun_tiny/w013
    - data/luna_worlds_onesun_tiny/w014
    - data/luna_worlds_onesun_tiny/w015
    - data/luna_worlds_twosun_tiny/w000
    - data/luna_worlds_twosun_tiny/w001
    - data/luna_worlds_twosun_tiny/w002
    - data/luna_worlds_twosun_tiny/w003
    - data/luna_worlds_twosun_tiny/w004
    - data/luna_worlds_twosun_tiny/w005
    - data/luna_worlds_twosun_tiny/w006
    - data/luna_worlds_twosun_tiny/w007
