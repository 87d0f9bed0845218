# Model selection without the held-out sets: worlds of the training family that the candidate
# models do not train on. The 16 worlds of luna_worlds_tiny (configs/data/luna_worlds_tiny.yaml
# worlds.count=16) are set aside for this when training on luna_worlds_big_tiny; their 120 m
# train zones (32 locations each, 196 candidates at 5 m) are the selection queries.
# python evaluate.py --config configs/search/eval_val_worlds_tiny.yaml --checkpoint RUN/best.pt
# (The family's own val zones are 60 m: 4 candidates, too few for Best N. Their val AUC in
# training is a poor guide on worlds this small: a val map's 50 m margin reaches into the
# train zone, whose terrain a model memorises, so negatives there look like matches.)
base: configs/search/eval_tiny.yaml
base_overrides: ["methods=[model, ncc, random]"]
out: runs/eval_val_worlds_tiny
num_queries: 512
sets:
  - {name: luna_worlds_tiny (16 worlds) train zones, dataset: data/luna_worlds_tiny, zone: train}
sun_bins_deg: [10.0, 20.0, 40.0, 60.0]
