# Real terrain and texture (issue 13 section 2) beside the procedural test zone, one table.
# python evaluate.py --config configs/search/eval_real_pit.yaml --onnx models/v0_tiny
# Datasets: planet-nn generate --config configs/data/luna_tiny.yaml --out data/luna_tiny and
#           planet-nn generate --config configs/data/real_tranquillitatis_pit.yaml --out data/real_tranquillitatis_pit
base: configs/search/eval_tiny.yaml   # grid (50 m windows every 5 m), search, methods, distances
base_overrides: []
out: runs/eval_real_pit
num_queries: 200                      # luna_tiny test: 200 (175 with the window in the zone); the pit: 150
sets:                                 # the first is the reference of the targets column
  - {name: procedural (luna_tiny test), dataset: data/luna_tiny, zone: test}
  - {name: real (Tranquillitatis pit), dataset: data/real_tranquillitatis_pit, zone: test}
sun_bins_deg: [10.0, 20.0, 40.0, 60.0]
target_recall_ratio: 0.8
target_best_n_10m_pct: 2.5
