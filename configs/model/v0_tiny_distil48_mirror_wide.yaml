# v0 MatchNet, tiny, distilled with paired mirrors on the one-sun family and the wide-offset
# family (issue 10): the recipe of v0_tiny_distil48_mirror.yaml with its two-sun family
# replaced by configs/data/luna_worlds_wideoffset_tiny.yaml (the same worlds and orbital suns,
# the rover's sun up to 45 deg from its map's instead of 30). One variable changed: the
# selection families' offset slice shows R@1 falling beyond 30 deg.
# python train.py --config configs/model/v0_tiny_distil48_mirror_wide.yaml --out runs/v0_distil48_mirror_wide
extends: configs/model/v0_tiny_distil48_mirror.yaml   # its model, teacher, training and mirrors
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
    - data/luna_worlds_wideoffset_tiny/w000
    - data/luna_worlds_wideoffset_tiny/w001
    - data/luna_worlds_wideoffset_tiny/w002
    - data/luna_worlds_wideoffset_tiny/w003
    - data/luna_worlds_wideoffset_tiny/w004
    - data/luna_worlds_wideoffset_tiny/w005
    - data/luna_worlds_wideoffset_tiny/w006
    - data/luna_worlds_wideoffset_tiny/w007
    - data/luna_worlds_wideoffset_tiny/w008
    - data/luna_worlds_wideoffset_tiny/w009
    - data/luna_worlds_wideoffset_tiny/w010
    - data/luna_worlds_wideoffset_tiny/w011
    - data/luna_worlds_wideoffset_tiny/w012
    - data/luna_worlds_wideoffset_tiny/w013
    - data/luna_worlds_wideoffset_tiny/w014
    - data/luna_worlds_wideoffset_tiny/w015
    - data/luna_worlds_wideoffset_tiny/w016
    - data/luna_worlds_wideoffset_tiny/w017
    - data/luna_worlds_wideoffset_tiny/w018
    - data/luna_worlds_wideoffset_tiny/w019
    - data/luna_worlds_wideoffset_tiny/w020
    - data/luna_worlds_wideoffset_tiny/w021
    - data/luna_worlds_wideoffset_tiny/w022
    - data/luna_worlds_wideoffset_tiny/w023
