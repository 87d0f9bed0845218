# v0 MatchNet, tiny, on the thesis zones sized for 2 CPU cores (issue 11): the recipe of
# v0_tiny_worlds.yaml (InfoNCE on a 2 x 2 grid, 64 px) on the 20,000 train locations of
# configs/data/luna_cpu.yaml (one world, the thesis's one 30 deg sun), validated on its val zone.
# Its test zone (1.05 km, 40,401 candidates) is evaluation only: configs/search/eval_cpu.yaml.
# python train.py --config configs/model/v0_cpu.yaml --out runs/v0_cpu   (a rerun resumes)
# Shipped as models/v0_cpu: the same with data.train_shards=351 train.threads=2
# train.steps=27000 train.search_val.every=3000 (the first 17,550 train locations, 89.6 min on
# 2 cores), exported from best.pt (chosen by the val zone's search, here the last step): Best N
# 0.60% of the 40,401 test candidates at 5 m, 0.32% at 10 m (README "Thesis scale", "More
# steps, more of the zone").
seed: 0
model:
  name: matchnet
  depth: 18
  width: 0.25
  in_channels: 1
  input_hw: [64, 64]         # 50 m square at 0.78 m/px (the dataset's 224 px squares are resized)
  head_dim: 64
  pool_grid: 2
  objective: contrastive
train:
  steps: 6000
  batch_size: 32
  lr: 2.0e-3
  min_lr: 1.0e-5
  warmup_steps: 200
  weight_decay: 0.05
  grad_clip: 1.0
  amp: none
  channels_last: false
  device: cpu
  threads: 1
  val_every: 500
  val_batch_size: 64
  ckpt_every: 500
  log_every: 10
  # best.pt by the evaluation's own measure on the val zone (pair AUC did not pick the model
  # that searches best): mean Best N within 5 m, % of its 40,401 candidates, 300 queries
  best_metric: search_best_n_pct
  search_val:
    every: 1500
    distance_m: 5.0
    step_m: 5.0
    num_queries: 300
data:
  root: data/luna_cpu        # bash scripts/generate_luna_cpu.sh data/luna_cpu (background, resumable)
  train_zone: train
  val_zone: val
  max_val_pairs: 1000
  val_pairs_per_location: 2
  world_batches: false       # one world
  pairs:
    positive_fraction: 0.5
    near_fraction: 0.0
    lookalike_fraction: 0.0
    pairs_per_location: 4
  augment:
    enabled: true
