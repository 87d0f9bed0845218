# The in-distribution test zone and every held-out set in one table (issue 10 section 3).
# python evaluate.py --config configs/search/eval_heldout_tiny.yaml --onnx models/v0_tiny
# Datasets: planet-nn generate --config configs/data/<name>.yaml --out data/<name> (README).
base: configs/search/eval_tiny.yaml   # grid (50 m windows every 5 m), search, methods, distances
base_overrides: ["sun_align=true"]   # turn each map toward the model's training sun (README, "Sun alignment")
out: runs/eval_heldout_tiny
num_queries: 200                      # per set: each held-out set holds 200 test locations
sets:                                 # the first is the in-distribution reference of the targets
  - {name: in-distribution (luna_tiny test), dataset: data/luna_tiny, zone: test}
  - {name: unseen sun, dataset: data/heldout_sun_tiny, zone: test}
  - {name: unseen world, dataset: data/heldout_world_tiny, zone: test}
  - {name: unseen world + sun, dataset: data/heldout_world_sun_tiny, zone: test}
sun_bins_deg: [10.0, 20.0, 40.0, 60.0] # slice of the model's queries by the rover's sun elevation
target_recall_ratio: 0.8              # held-out R@1 within 5 m >= 0.8 x in-distribution
target_best_n_10m_pct: 2.5            # held-out Best N @ 10 m <= 2.5% of the candidates
