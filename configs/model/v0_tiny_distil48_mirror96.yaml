# v0 MatchNet, tiny, at 96 px (issue 10): the recipe of v0_tiny_distil48_mirror.yaml with one
# change, the input size: 96 x 96 instead of 64 x 64, the 50 m square at 0.52 m/px instead of
# 0.78 (the orbital map is 0.22 m/px; the 224 px squares are shrunk either way). The teacher
# stays the 64 px ensemble: it is handed each batch shrunk to its own size (train/distill.py).
# 2.25x the encoder's work, on the rover too.
# python train.py --config configs/model/v0_tiny_distil48_mirror96.yaml --out runs/v0_distil48_mirror96
extends: configs/model/v0_tiny_distil48_mirror.yaml   # its model, teacher, training and data
model:
  input_hw: [96, 96]         # 50 m square at 0.52 m/px
