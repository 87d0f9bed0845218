# v0 MatchNet, tiny, distilled on both light families with paired mirrors (issue 10): the recipe
# of v0_tiny_distil48.yaml, each training pair mirrored north-south half the time, query and
# map together (data.augment.paired_mirror_deg: 90). The families' suns stand east of the
# worlds (90 deg; the two-sun family 45-135, which the mirror keeps in 45-135), so a mirrored
# pair is one more pair of the same light, unlike paired_dihedral, which turned the light
# away. The search's test-time mirror (search.mirror) scores each window and its mirror.
# python train.py --config configs/model/v0_tiny_distil48_mirror.yaml --out runs/v0_distil48_mirror
# Measured (README "Two looks at every place"): step 9,000 searched with the mirror is the
# selection family's best (4.37% Best N @ 5 m) and is shipped as models/v0_tiny_distil48_mirror;
# better than v0_tiny_distil48.yaml's student on the unseen world + sun with either search.
extends: configs/model/v0_tiny_distil48.yaml   # its model, teacher, training and data
data:
  augment:
    paired_mirror_deg: 90.0
