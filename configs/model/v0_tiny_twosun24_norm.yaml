# v0 MatchNet, tiny, on the two-sun family with each input image standardised on its own
# (issue 10): the recipe of v0_tiny_twosun24.yaml, only `model.input_norm: image_all`. A high
# sun halves the orbital map's contrast (pixel std 11 at 53 deg against 22 at 29 deg on the
# sun-sweep worlds); with the fixed normalisation the net sees a map flatter than any it trained on.
# python train.py --config configs/model/v0_tiny_twosun24_norm.yaml --out runs/v0_twosun24_norm
# Measured: README "A sun per world, and where the light breaks".
extends: configs/model/v0_tiny_twosun24.yaml   # its data and training; only the normalisation here
model:
  input_norm: image_all      # each image to zero mean, unit std over all its pixels
