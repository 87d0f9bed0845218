# v1 MatchOffsetNet (thesis 4.4), tiny: the rover's 4 views against 4 views rendered in the
# twin world at a candidate place, match score + (dx, dy) offset. Trains on 2 CPU cores.
# python train.py --config configs/model/v1_tiny.yaml --out runs/v1_tiny   (models/v1_tiny)
# Needs a dataset with a fixed rover heading (random_yaw: false): candidates look the way the
# rover does. The first run renders twin views at offsets from every location once
# (data.twin_offsets, DATA/cache/twin_offsets/, about 2.5 min per 400 locations per core).
# What the choices below did (README "v1: what was measured"): the views as a strip instead
# of stacked channels, InfoNCE within one world, twin renders at offsets as the pairs, and
# the disparity offset head (each view's shift per cell of stage-1 features), the first
# offset head that learned the offset.
seed: 0
model:
  name: matchoffsetnet
  depth: 18
  width: 0.25
  in_channels: 4
  input_hw: [72, 128]        # the dataset's 144 x 256 views halved
  input_norm: image          # each view to zero mean, unit std over its imaged pixels
  view_layout: strip         # each view through one backbone; a feature panorama in azimuth order
  strip_rows: 3              # the whole 3 x 4 final feature map of each view is kept
  strip_cols: 4
  head_dim: 256
  dropout: 0.1
  objective: contrastive     # InfoNCE over the batch (one world's locations) and the 10-30 m near misses
  offset_head: disparity     # offset from each view's shift between the two sides, per cell
  corr_stage: 1              # compared on stage-1 features (stride 4: 18 x 32 per view)
  disp_rows: 1               # shifts of up to 1 row (4 px) up or down
  disp_cols: 6               # and 6 columns (24 px, 17 deg) left or right
  disp_grid: [3, 4]          # cells per view (row bands x column blocks) of a soft-argmax each
  offset_hidden: 256
  offset_loss_weight: 10.0
  match_radius_m: 5.0
train:
  steps: 3000
  batch_size: 32
  lr: 2.0e-3
  min_lr: 1.0e-5
  warmup_steps: 100
  weight_decay: 0.05
  grad_clip: 1.0
  amp: none                  # bf16 autocast was 8x slower for these 1-channel convs on this CPU
  channels_last: false
  device: cpu
  threads: 1                 # 1 torch thread: on 2 shared busy cores more threads ran slower
  val_every: 250
  val_batch_size: 64
  ckpt_every: 250
  log_every: 10
  best_metric: auc
data:
  root:                      # the family's first 8 worlds (generate: README "Many worlds"); the
                            # suite itself may hold more, this recipe trains on these
    - data/luna_worlds_onesun_tiny/w000
    - data/luna_worlds_onesun_tiny/w001
    - data/luna_worlds_onesun_tiny/w002
    - data/luna_worlds_onesun_tiny/w003
    - data/luna_worlds_onesun_tiny/w004
    - data/luna_worlds_onesun_tiny/w005
    - data/luna_worlds_onesun_tiny/w006
    - data/luna_worlds_onesun_tiny/w007
  train_zone: train
  val_zone: val
  world_batches: true        # every batch from one world: its negatives share its sun
  max_val_pairs: 768
  val_pairs_per_location: 3
  twin_offsets:              # per location: 4 renders within 4.5 m (matches), 2 at 10-30 m
    positives: 4
    sigma_m: 2.5
    max_positive_m: 4.5
    hard: 2
    hard_min_m: 10.0
    hard_max_m: 30.0
  pairs:
    v1_far_fraction: 0.2     # and 20% another location's view, at least 15 m away
    v1_far_min_m: 15.0
    match_radius_m: 5.0
  augment:
    enabled: true
