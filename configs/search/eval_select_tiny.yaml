# Model selection on the selection family (configs/data/luna_select_tiny.yaml): four worlds no
# training config renders, denser than any training world, each lit at 22-26 deg from
# 150-200 deg with the rover's sun up to 40 deg of azimuth away from the map's. Drawn the way
# the held-out sets are drawn but not of them, so choosing members, weights or checkpoints here
# rewards what carries to an unseen world and sun, not the training families' own light.
# 120 m val zones: 196 candidates at 5 m, 200 locations each.
# python evaluate.py --config configs/search/eval_select_tiny.yaml --onnx MODEL
# Dataset: planet-nn generate --config configs/data/luna_select_tiny.yaml --out data/luna_select_tiny --workers 2
base: configs/search/eval_tiny.yaml
base_overrides: ["sun_align=true", "methods=[model, ncc, random]"]
out: runs/eval_select_tiny
num_queries: 800                      # 200 per world
sets:
  - name: selection family val zones (w000-w003)
    dataset: data/luna_select_tiny
    zone: val
sun_bins_deg: [20.0, 22.0, 24.0, 26.0, 28.0]
