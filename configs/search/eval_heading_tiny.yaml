# Rovers that do not face north (evaluation only; README "Rovers that do not face north"):
# luna_tiny's test zone with its rovers facing north, and 200 rovers facing anywhere in it.
# heading_align turns each query and its windows by the rover's heading modulo 90 deg, so the cameras lie
# along the image axes as in training; `'base_overrides=["sun_align=true"]'` searches without it.
base: configs/search/eval_tiny.yaml   # grid (50 m windows every 5 m), search, methods, distances
base_overrides: ["sun_align=true", "heading_align=true"]
out: runs/eval_heading_tiny
num_queries: 200                      # per set: 200 test locations
sets:                                 # the first is the reference of the targets
  - {name: "in-distribution (luna_tiny test, facing north)", dataset: data/luna_tiny, zone: test}
  - {name: "unseen headings (luna_tiny's zone, any heading)", dataset: data/heldout_heading_tiny, zone: test}
sun_bins_deg: [10.0, 20.0, 40.0, 60.0] # slice of the model's queries by the rover's sun elevation
target_recall_ratio: 0.8              # R@1 within 5 m >= 0.8 x in-distribution
target_best_n_10m_pct: 2.5            # Best N @ 10 m <= 2.5% of the candidates
