# Best-N evaluation on the tiny dataset (configs/data/luna_tiny.yaml: 120 m test zone).
# python evaluate.py --config configs/search/eval_tiny.yaml --checkpoint runs/v0_tiny/best.pt
dataset: data/luna_tiny        # `planet-nn generate --config configs/data/luna_tiny.yaml --out data/luna_tiny`
zone: test
out: runs/eval_tiny
methods: [model, sad, ssd, ncc, random]
grid:
  window_m: 50.0               # thesis: 50 m candidate windows
  step_m: 5.0                  # thesis: 5 m steps
search:
  top_n: 100
  nms_radius_m: 10.0           # the overlay shows 10 distinct places
  chunk_rows: 2048
  batch_size: 32
regions:                       # the tiny zone is 120 m: a 100 m sub-region (121 candidates) and the zone (225)
  - {name: sub100, size_m: 100.0, num_queries: 50}
  - {name: zone, size_m: null, num_queries: 200}
distances_m: [0.0, 2.5, 5.0, 7.5, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0]
input_px: 224                  # used by the baselines' figures only; the model's own input size wins
overlay_queries: 3
overlay_top_n: 10
seed: 0
index_dir: null                # null = <out>/index
zone_margin_m: null            # null = the dataset's orbital_margin_m
