# Model selection under a low sun: the second selection family (configs/data/luna_select_lowsun_tiny.yaml),
# four more worlds drawn as the first (4x-4.8x K, maps lit from 150-200 deg) but each map lit
# at 13-17 deg and its rover at 10-20 deg, the held-out families' elevations. A model is chosen
# by the mean of its Best N @ 5 m % on both selection families (README "Choosing under a
# low sun"); neither is a held-out set, nothing here trains.
# python evaluate.py --config configs/search/eval_select_lowsun_tiny.yaml --onnx MODEL
# Dataset: planet-nn generate --config configs/data/luna_select_lowsun_tiny.yaml --out data/luna_select_lowsun_tiny --workers 2
extends: configs/search/eval_select_tiny.yaml   # its base, grid, queries and methods
out: runs/eval_select_lowsun_tiny
sets:
  - name: low-sun selection family val zones (w000-w003)
    dataset: data/luna_select_lowsun_tiny
    zone: val
sun_bins_deg: [10.0, 12.0, 14.0, 16.0, 18.0, 20.0]
