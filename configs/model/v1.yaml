# v1 MatchOffsetNet (thesis 4.4) at thesis size: ResNet-50 on each of the 4 views, the
# recipe of configs/model/v1_tiny.yaml (strip layout, InfoNCE in world batches, correlation
# offset head, twin renders at offsets). Meant for a GPU (device: cuda); multi-GPU:
# torchrun --nproc_per_node N train.py ...
seed: 0
model:
  name: matchoffsetnet
  depth: 50
  width: 1.0
  in_channels: 4
  input_hw: [144, 256]       # a 5 x 8 final feature map per view
  input_norm: image
  view_layout: strip
  strip_rows: 1
  strip_cols: 4
  head_dim: 256
  dropout: 0.1
  objective: contrastive
  offset_head: correlation
  corr_stage: 4
  offset_hidden: 256
  offset_loss_weight: 10.0
  match_radius_m: 5.0
train:
  steps: 30000
  batch_size: 64
  lr: 1.0e-3
  min_lr: 1.0e-6
  warmup_steps: 1000
  grad_clip: 1.0
  amp: bf16
  channels_last: true
  device: cuda
  val_every: 1000
  val_batch_size: 128
  ckpt_every: 1000
  log_every: 50
  best_metric: auc
data:
  root: data/luna2
  train_zone: train
  val_zone: val
  max_val_pairs: 5000
  num_workers: 8
  world_batches: true
  twin_offsets: {positives: 4, sigma_m: 2.5, max_positive_m: 4.5, hard: 2, hard_min_m: 10.0, hard_max_m: 30.0}
  pairs:
    v1_far_fraction: 0.2
    v1_far_min_m: 50.0
    match_radius_m: 5.0
  augment:
    enabled: true
