# v0 MatchNet, tiny, on the thesis zones, with hard negatives mined from the map (issue 11):
# configs/model/v0_cpu.yaml plus data.hard_negatives. From epoch 1 on, every epoch starts by
# scoring each train location's query against the train zone's map on a 10 m grid (about
# 44,000 windows) and keeping the 8 best-scoring windows that do not overlap its square;
# every positive pair then carries one of them as an extra InfoNCE negative for its query.
# The ablation against models/v0_cpu (same data, steps and seed; random negatives only):
# python train.py --config configs/model/v0_cpu_mined.yaml --out runs/v0_cpu_mined data.train_shards=150 train.threads=2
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
  best_metric: auc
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
  hard_negatives:
    start_epoch: 1           # epoch 0 on random negatives: an untrained model mines noise
    every_epochs: 1
    grid_m: 10.0
    top_k: 8
