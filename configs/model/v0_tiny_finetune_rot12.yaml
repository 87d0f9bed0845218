# The default trained on from its own export (issue 10): models/v0_tiny_distil48_mirror's
# weights back from its ONNX graphs (train.init_from; models/onnx_weights.py), its norms'
# statistics kept (model.freeze_norm_stats), 2,000 more steps at a tenth of the learning rate,
# every pair (and its mined negative) turned by one angle drawn from +-12 deg
# (data.augment.paired_rotation_deg), the default itself as the teacher (half the loss its
# in-batch score rows). The question: can a single look learn what the rotation looks add
# (README "Turned looks")? Only the first 8 one-sun worlds are trained on (the default's
# other 40 are not regenerated here); configs/model/v0_tiny_finetune_plain.yaml is the same run
# without the turns, the control.
# python train.py --config configs/model/v0_tiny_finetune_rot12.yaml --out runs/finetune_rot12
extends: configs/model/v0_tiny_distil48_mirror.yaml   # its model, pairs, augmentation and search validation
model:
  freeze_norm_stats: true
train:
  init_from: models/v0_tiny_distil48_mirror
  steps: 2000
  lr: 2.0e-4
  min_lr: 1.0e-6
  warmup_steps: 50
  threads: 1
  val_every: 250
  ckpt_every: 250
  search_val:
    every: 500
  keep_every: 500
  distill:
    teacher: models/v0_tiny_distil48_mirror
    weight: 0.5
    threads: 1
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
  augment:
    paired_rotation_deg: 12.0
