# Model and search selection on worlds like the training ones: the in-range selection family
# (configs/data/luna_select_inrange_tiny.yaml), four worlds drawn inside the training ranges
# under the training sun, val zones only. A choice made on the two other selection families
# must not lose here beyond its paired interval (README "Turned looks"). Not a held-out set.
# python evaluate.py --config configs/search/eval_select_inrange_tiny.yaml --onnx MODEL
# Dataset: planet-nn generate --config configs/data/luna_select_inrange_tiny.yaml --out data/luna_select_inrange_tiny --workers 2
extends: configs/search/eval_select_tiny.yaml   # its base, grid, queries and methods
out: runs/eval_select_inrange_tiny
sets:
  - name: in-range selection family val zones (w000-w003)
    dataset: data/luna_select_inrange_tiny
    zone: val
sun_bins_deg: [20.0, 40.0]
