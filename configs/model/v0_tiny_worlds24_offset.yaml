# v0 MatchNet, tiny, the recipe of v0_tiny_worlds24.yaml with positives moved up to half a grid
# cell (issue 10): each positive's orbital square is centred U(-2.5, 2.5) m per axis from the
# query's place (data.pairs.positive_offset_m), as a 5 m grid search meets the rover: up to
# 2.5 m from the nearest window centre on each axis. Only the positives differ from the recipe.
# python train.py --config configs/model/v0_tiny_worlds24_offset.yaml --out runs/v0_worlds24_offset
# Measured (README "Positives half a cell off", seeds 0 and 1): R@1 within 5 m up on every
# held-out family, Best N worse on the unseen worlds; not adopted by the selection families.
# data.pairs.positive_offset_m=1.25 (the README's second table): less R@1, a lighter tail.
extends: configs/model/v0_tiny_worlds24.yaml   # its model, training and data; only the positives here
data:
  pairs:
    positive_offset_m: 2.5
