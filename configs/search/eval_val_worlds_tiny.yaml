# Model selection without the held-out sets: a val zone no candidate model trained on.
# python evaluate.py --config configs/search/eval_val_worlds_tiny.yaml --checkpoint RUN/best.pt
# (The family's own val zones are 60 m: 4 candidates, too few for Best N; their pairs give
# the training run's val AUC instead.)
base: configs/search/eval_tiny.yaml
base_overrides: ["methods=[model, ncc, random]"]
out: runs/eval_val_worlds_tiny
num_queries: 200
sets:
  - {name: luna_tiny val, dataset: data/luna_tiny, zone: val}
sun_bins_deg: [10.0, 20.0, 40.0, 60.0]
