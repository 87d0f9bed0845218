# The paired-turn fine-tune of v0_tiny_finetune24_rot12.yaml on all of the default's data: both
# families' 24 worlds (48 members), as models/v0_tiny_distil48_mirror trained on.
# planet-nn generate --config configs/data/luna_worlds_onesun_tiny.yaml --out data/luna_worlds_onesun_tiny --workers 2 worlds.count=24
# planet-nn generate --config configs/data/luna_worlds_twosun_tiny.yaml --out data/luna_worlds_twosun_tiny --workers 2
# python train.py --config configs/model/v0_tiny_finetune48_rot12.yaml --out runs/finetune48_rot12   # seed=1: _s1
extends: configs/model/v0_tiny_finetune24_rot12.yaml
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
    - data/luna_worlds_onesun_tiny/w016
    - data/luna_worlds_onesun_tiny/w017
    - data/luna_worlds_onesun_tiny/w018
    - data/luna_worlds_onesun_tiny/w019
    - data/luna_worlds_onesun_tiny/w020
    - data/luna_worlds_onesun_tiny/w021
    - data/luna_worlds_onesun_tiny/w022
    - data/luna_worlds_onesun_tiny/w023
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
