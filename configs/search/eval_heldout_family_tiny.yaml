# The in-distribution test zone and the three held-out families in one table (issue 10
# section 3): four maps per condition where eval_heldout_tiny.yaml has one, so a held-out row
# is the pooled result of four maps and table 3 shows how far the maps differ.
# python evaluate.py --config configs/search/eval_heldout_family_tiny.yaml --onnx models/v0_tiny
# Datasets: planet-nn generate --config configs/data/<name>.yaml --out data/<name> --workers 2
base: configs/search/eval_tiny.yaml   # grid (50 m windows every 5 m), search, methods, distances
base_overrides: ["sun_align=true"]   # turn each map toward the model's training sun (README, "Sun alignment")
out: runs/eval_heldout_family_tiny
num_queries: 800                      # per family: 200 test locations on each of its 4 maps
sets:                                 # the first is the in-distribution reference of the targets
  - {name: in-distribution (luna_tiny test), dataset: data/luna_tiny, zone: test, num_queries: 200}
  # four unseen worlds inside the training ranges, the training sun: the same reference on four maps
  - {name: in-range worlds (4 worlds), dataset: data/heldout_inrange_family_tiny, zone: test, reference: true}
  - {name: unseen sun (4 suns), dataset: data/heldout_sun_family_tiny, zone: test}
  - {name: unseen world (4 worlds), dataset: data/heldout_world_family_tiny, zone: test}
  - {name: unseen world + sun (4 worlds), dataset: data/heldout_world_sun_family_tiny, zone: test}
sun_bins_deg: [10.0, 20.0, 40.0, 60.0] # slice of the model's queries by the rover's sun elevation
target_recall_ratio: 0.8              # held-out R@1 within 5 m >= 0.8 x in-distribution
target_best_n_10m_pct: 2.5            # held-out Best N @ 10 m <= 2.5% of the candidates
