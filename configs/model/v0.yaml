# v0 MatchNet (thesis 4.3, PLaNNet) at thesis size: pre-activation ResNet-50, 224 px, head 256,
# dropout 0.3. Meant for a GPU (device: cuda); multi-GPU: torchrun --nproc_per_node N train.py ...
# The thesis froze an ImageNet extractor; here it trains from scratch unless model.pretrained
# names a local weight file (then set model.grey_to_rgb: true and model.freeze_backbone: true).
seed: 0
model:                       # planet_nn.models.config.PRESETS["v0"]
  name: matchnet
  depth: 50
  width: 1.0
  in_channels: 1
  input_hw: [224, 224]       # 50 m at 0.22 m/px, as the thesis
  head_dim: 256
  dropout: 0.3
train:
  steps: 30000
  batch_size: 128            # global batch over all GPUs
  lr: 1.0e-3
  min_lr: 1.0e-6
  warmup_steps: 1000
  weight_decay: 0.05
  grad_clip: 1.0
  amp: bf16
  channels_last: true
  device: cuda
  val_every: 1000
  val_batch_size: 256
  ckpt_every: 1000
  log_every: 50
  best_metric: auc
data:
  root: data/luna            # `planet-nn generate --config configs/data/luna.yaml --out data/luna`
  train_zone: train
  val_zone: val
  max_val_pairs: 10000
  num_workers: 8
  pairs:
    positive_fraction: 0.5
    near_fraction: 0.0
    lookalike_fraction: 0.0
  augment:
    enabled: true
