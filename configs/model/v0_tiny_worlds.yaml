# v0 MatchNet, tiny, trained on many procedural worlds and suns (issue 10): the pair turned
# as a whole, photometric noise on both sides, per-image input standardisation, InfoNCE over
# all-positive batches. python train.py --config configs/model/v0_tiny_worlds.yaml --out runs/v0_tiny_worlds
# Measured (README "Measured", ablation): it does NOT generalise (below random at 10 m on the
# held-out sets), so it is not shipped; models/v0_tiny stays the default. Kept as the record.
seed: 0
model:
  name: matchnet
  depth: 18
  width: 0.25
  in_channels: 1
  input_hw: [64, 64]         # 50 m square at 0.78 m/px
  head_dim: 64
  pool_grid: 2               # 2 x 2 layout of the final features
  objective: contrastive     # InfoNCE over in-batch negatives
  input_norm: image          # each image to zero mean, unit std: exposure and albedo level drop out
train:
  steps: 3000
  batch_size: 32
  lr: 2.0e-3
  min_lr: 1.0e-5
  warmup_steps: 200
  weight_decay: 0.05
  grad_clip: 1.0
  amp: none
  channels_last: false
  device: cpu
  threads: 1                 # measured on the shared 2 cores: 0.18 s per step with 1 thread, 0.8-6 s with 2
  val_every: 500
  val_batch_size: 64
  ckpt_every: 500
  log_every: 10
  best_metric: auc
data:
  # 10 worlds x 280 train locations (configs/data/luna_worlds_big_tiny.yaml); heldout_* sets
  # are refused (eval_only). The 16 small worlds of luna_worlds_tiny are kept for selection
  # (configs/search/eval_val_worlds_tiny.yaml).
  root: data/luna_worlds_big_tiny
  train_zone: train
  val_zone: val
  max_val_pairs: null        # every val pair of every world
  val_pairs_per_location: 2  # the family's val zones are small (24 locations per world)
  val_positive_fraction: 0.5 # validation pairs: half matches, half non-overlapping random squares
  pairs:
    positive_fraction: 1.0     # every pair a match: InfoNCE's negatives are the batch's other maps
    near_fraction: 0.0
    lookalike_fraction: 0.0
    pairs_per_location: 4      # 4 draws of each location per epoch, each augmented anew
  augment:
    enabled: true
    brightness: 0.2
    contrast: 0.4
    gamma: 0.4
    blur_probability: 0.5
    blur_sigma_px: 1.5
    noise_std: 0.04
    map_side: true
    paired_dihedral: true    # query and map turned / mirrored together: light from every azimuth
