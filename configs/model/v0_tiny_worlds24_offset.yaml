# v0 MatchNet, tiny, the recipe of v0_tiny_worlds24.yaml with positives moved up to a quarter of a
# grid cell (issue 10): each positive's orbital square is centred U(-1.25, 1.25) m per axis from
# the query's place (data.pairs.positive_offset_m), as a 5 m grid search meets the rover off the
# window centre. Only the positives differ from the recipe.
# python train.py --config configs/model/v0_tiny_worlds24_offset.yaml --out runs/v0_worlds24_offset125
# Measured (README "Positives half a cell off", seeds 0, 1 and 2 against the recipe's): 1.25 m
# raises R@1 within 5 m on both selection families by the three seeds' mean (0.201 -> 0.217,
# 0.144 -> 0.155) with no seed's Best N @ 5 m worse beyond its interval, and on 11 of 12 held-out
# rows: adopted for this teacher-free recipe. data.pairs.positive_offset_m=2.5 (a half cell, the
# first try, two seeds): more R@1, a heavier tail, not adopted.
extends: configs/model/v0_tiny_worlds24.yaml   # its model, training and data; only the positives here
data:
  pairs:
    positive_offset_m: 1.25
