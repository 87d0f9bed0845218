# v1 MatchOffsetNet, tiny, strip layout (issue 12): each view through one backbone, features
# kept as a panorama in azimuth order; twin renders at offsets from every location as pairs.
# python train.py --config configs/model/v1_tiny_strip.yaml --out runs/v1_tiny_strip
seed: 0
model:
  name: matchoffsetnet
  depth: 18
  width: 0.25
  in_channels: 4
  input_hw: [72, 128]
  input_norm: image
  view_layout: strip
  strip_rows: 1
  strip_cols: 4
  head_dim: 256
  dropout: 0.1
  objective: contrastive
  match_radius_m: 5.0
  offset_loss_weight: 1.0
train:
  steps: 1500
  batch_size: 32
  lr: 2.0e-3
  min_lr: 1.0e-5
  warmup_steps: 100
  weight_decay: 0.05
  grad_clip: 1.0
  amp: none
  channels_last: false
  device: cpu
  threads: 1
  val_every: 250
  val_batch_size: 64
  ckpt_every: 250
  log_every: 10
  best_metric: auc
data:
  root: data/luna_worlds_onesun_tiny
  train_zone: train
  val_zone: val
  world_batches: true
  max_val_pairs: 768
  val_pairs_per_location: 3
  twin_offsets:
    positives: 4
    sigma_m: 2.5
    max_positive_m: 4.5
    hard: 2
    hard_min_m: 10.0
    hard_max_m: 30.0
  pairs:
    v1_far_fraction: 0.2
    v1_far_min_m: 15.0
    match_radius_m: 5.0
  augment:
    enabled: true
