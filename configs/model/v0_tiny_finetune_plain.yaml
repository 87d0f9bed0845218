# The control of v0_tiny_finetune_rot12.yaml: the same run from the default's export on the
# same 8 worlds, without the paired turns, so what the turns do is told apart from what
# training on 8 of the default's 48 worlds does.
# python train.py --config configs/model/v0_tiny_finetune_plain.yaml --out runs/finetune_plain
extends: configs/model/v0_tiny_finetune_rot12.yaml
data:
  augment:
    paired_rotation_deg: 0.0
