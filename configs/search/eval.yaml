# Best-N evaluation as in the thesis (4.3.2.2, fig. 4.10): the 1.05 km test zone of the full
# dataset (configs/data/luna.yaml), a 300 m sub-region (2,601 candidates, 50 queries) and the
# whole zone (40,401 candidates, 300 queries), 50 m windows every 5 m.
# python evaluate.py --config configs/search/eval.yaml --checkpoint runs/v0/best.pt
dataset: data/luna
zone: test
out: runs/eval
methods: [model, sad, ssd, ncc, random]
grid:
  window_m: 50.0
  step_m: 5.0
search:
  top_n: 100
  nms_radius_m: 10.0
  chunk_rows: 2048
  batch_size: 64
regions:
  - {name: sub300, size_m: 300.0, num_queries: 50}
  - {name: zone, size_m: null, num_queries: 300}
distances_m: [0.0, 2.5, 5.0, 7.5, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0, 75.0, 100.0]
input_px: 224
overlay_queries: 3
overlay_top_n: 10
seed: 0
index_dir: null
zone_margin_m: null
