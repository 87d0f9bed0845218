# v0 MatchNet, tiny, distilled on both light families of the same 24 worlds (issue 10): the
# recipe of v0_tiny_distil24.yaml (the same teacher, weight 0.5, 12,000 steps) on the one-sun
# family and the two-sun family (configs/data/luna_worlds_twosun_tiny.yaml: a sun per world,
# 25-50 deg, the rover's near it) together, 48 member datasets, every batch from one of them.
# The teacher's two-sun member learnt those suns; a student shown only one sun never sees the
# images on which it knows better.
# python train.py --config configs/model/v0_tiny_distil48.yaml --out runs/v0_distil48
# Measured (README "The student shown both lights"): the selection family's best so far (step
# 7,500: 5.15% @ 5 m); on the held-out sets better than v0_tiny_distil24 under the unseen sun
# only, level on the mean. Not shipped.
extends: configs/model/v0_tiny_distil24.yaml   # its model, training and teacher; only the data here
data:
  root:                      # both families' 24 worlds (generate: README "Many worlds")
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
