# v1 MatchOffsetNet (thesis 4.4) at thesis size: ResNet-50 behind a learned stem for the 4
# stacked views. Meant for a GPU (device: cuda); multi-GPU: torchrun --nproc_per_node N train.py ...
seed: 0
model:                       # planet_nn.models.config.PRESETS["v1"]
  name: matchoffsetnet
  depth: 50
  width: 1.0
  in_channels: 4
  input_hw: [144, 256]
  stem_stride: 1
  head_dim: 256
  dropout: 0.3
  match_radius_m: 5.0
  offset_loss_weight: 1.0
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
  pairs:
    v1_offset_sigma_m: 5.0
    v1_far_fraction: 0.2
    v1_far_min_m: 50.0
    match_radius_m: 5.0
  augment:
    enabled: true
