# v0 MatchNet, tiny: the shipped default's recipe (v0_tiny_distil48_mirror.yaml: both light
# families of the same 24 worlds, paired mirrors, weight 0.5, 12,000 steps) with the teacher of
# v0_tiny_distil24_offset_mirror.yaml (runs/ens_offset125: the three seeds of
# v0_tiny_worlds24_offset.yaml as one ensemble, made by the commands in that file) and positives
# moved 1.25 m. The default's own teacher is gone; this one's recipe is in the repository.
# python train.py --config configs/model/v0_tiny_distil48_offset_mirror.yaml --out runs/v0_distil48_offset_mirror train.threads=1
# Measured (README "The same teacher with the default's data", seeds 0 and 1): level with the
# default on the selection families by Best N @ 5 m, R@1 not higher on either: not shipped; on the
# held-out families level or better (seed 0 better under the unseen suns).
extends: configs/model/v0_tiny_distil48_mirror.yaml   # its model, training, data and mirrors
train:
  distill:
    teacher: runs/ens_offset125
data:
  pairs:
    positive_offset_m: 1.25
