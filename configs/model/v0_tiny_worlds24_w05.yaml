# v0 MatchNet, tiny, the recipe of v0_tiny_worlds24.yaml with twice the channels (issue 10):
# pre-activation ResNet-18 at width x0.5 instead of x0.25 (4x the weights and encoder FLOPs),
# to ask whether the tiny network's capacity is what holds it back on unseen worlds. At 64 px
# the step time is set mostly by the data, not the network: 7 steps/s on 2 threads against 6.6.
# python train.py --config configs/model/v0_tiny_worlds24_w05.yaml --out runs/v0_worlds24_w05
# Measured (README "Twice the channels", seeds 0, 1 and 2 against the recipe's): not adopted;
# seeds move the selection families more than the width does, the unseen suns lose R@1 under
# every seed; 23 MB exported against 6 MB.
extends: configs/model/v0_tiny_worlds24.yaml   # its data and training; only the width here
model:
  width: 0.5
