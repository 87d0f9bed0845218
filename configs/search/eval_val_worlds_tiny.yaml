# Model selection without the held-out sets: the val zones of the training family.
# python evaluate.py --config configs/search/eval_val_worlds_tiny.yaml --checkpoint RUN/best.pt
base: configs/search/eval_tiny.yaml
base_overrides: [methods=[model, ncc, random]]
out: runs/eval_val_worlds_tiny
num_queries: 200
sets:
  - {name: luna_tiny val, dataset: data/luna_tiny, zone: val}
  - {name: luna_worlds_tiny val, dataset: data/luna_worlds_tiny, zone: val}
sun_bins_deg: [10.0, 20.0, 40.0, 60.0]
