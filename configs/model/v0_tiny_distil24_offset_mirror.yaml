# v0 MatchNet, tiny, distilled from a teacher whose recipe is in this repository (issue 10): the
# recipe of v0_tiny_distil24.yaml (the one-sun family's 24 worlds, weight 0.5, 12,000 steps)
# with the ensemble of the three seeds of v0_tiny_worlds24_offset.yaml as teacher, positives
# moved 1.25 m as that recipe's, and each pair mirrored north-south half the time as
# v0_tiny_distil48_mirror.yaml's. The teacher (README "A teacher on disk"):
#   python train.py --config configs/model/v0_tiny_worlds24_offset.yaml --out runs/v0_worlds24_offset125 train.threads=1   # seed=1, seed=2: _s1, _s2
#   planet-nn export --checkpoint runs/v0_worlds24_offset125/best.pt --out runs/export_v0_worlds24_offset125            # and _s1, _s2
#   planet-nn ensemble runs/export_v0_worlds24_offset125 runs/export_v0_worlds24_offset125_s1 runs/export_v0_worlds24_offset125_s2 --out runs/ens_offset125
# python train.py --config configs/model/v0_tiny_distil24_offset_mirror.yaml --out runs/v0_distil24_offset_mirror train.threads=1
# Measured (README "A teacher on disk", seeds 0 and 1): not shipped; R@1 within 5 m below the
# default's on the selection family under both seeds; better than the default in distribution,
# worse under the unseen suns: shown one light, the student loses the other.
extends: configs/model/v0_tiny_distil24.yaml   # its model, training, data and distillation weight
train:
  distill:
    teacher: runs/ens_offset125
data:
  pairs:
    positive_offset_m: 1.25
  augment:
    paired_mirror_deg: 90.0
