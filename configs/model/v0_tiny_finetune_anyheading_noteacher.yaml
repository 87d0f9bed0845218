# v0_tiny_finetune_anyheading.yaml without the teacher: the default scores a turned camera
# square worse than a north-facing one (R@1 0.41 against 0.74), so its in-batch rows may hold
# the student to that; this run learns from the labels alone (InfoNCE), the same data and steps.
# python train.py --config configs/model/v0_tiny_finetune_anyheading_noteacher.yaml --out runs/finetune_anyheading_noteacher
extends: configs/model/v0_tiny_finetune_anyheading.yaml
train:
  distill: null
