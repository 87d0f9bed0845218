# v1 MatchOffsetNet (thesis 4.4), tiny: 4 rover views vs 4 twin-world views, match + offset.
# python train.py --config configs/model/v1_tiny.yaml --out runs/v1_tiny [data.root=DATA]
# The dataset must have a fixed rover heading (luna_tiny with random_yaw=false): the map-side
# views of another location must look the same way as the rover's (heading is known).
seed: 0
model:                       # planet_nn.models.config.PRESETS["v1_tiny"]
  name: matchoffsetnet
  depth: 18
  width: 0.25
  in_channels: 4
  input_hw: [72, 128]        # the dataset's 144 x 256 views halved
  head_dim: 64
  stem_channels: 16
  match_radius_m: 5.0
  offset_loss_weight: 1.0
train:
  steps: 600
  batch_size: 32
  lr: 2.0e-3
  min_lr: 1.0e-5
  warmup_steps: 50
  grad_clip: 1.0
  amp: none
  channels_last: false
  device: cpu
  threads: 1                 # 1 torch thread: on 2 shared busy cores, 2 threads ran ~15x slower (bench)
  val_every: 100
  val_batch_size: 64
  ckpt_every: 100
  log_every: 10
  best_metric: auc
data:
  root: data/luna_tiny
  train_zone: train
  val_zone: val
  max_val_pairs: 400
  pairs:
    v1_offset_sigma_m: 5.0   # thesis fig. 4.15: candidates at a Gaussian offset from the rover
    v1_far_fraction: 0.2     # and uniformly far away
    v1_far_min_m: 50.0
    match_radius_m: 5.0      # a candidate within 5 m is a match
  augment:
    enabled: true
