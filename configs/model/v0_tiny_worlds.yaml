# v0 MatchNet, tiny, trained on many procedural worlds (issue 10): the shipped recipe of
# v0_tiny.yaml on the 8 worlds of configs/data/luna_worlds_onesun_tiny.yaml, every batch
# from one world (data.world_batches: InfoNCE's negatives then share the positive's sun and
# terrain statistics, so lighting is no shortcut). Shipped as models/v0_tiny_worlds.
# python train.py --config configs/model/v0_tiny_worlds.yaml --out runs/v0_tiny_worlds
# Measured (README "What training variety did"): better than models/v0_tiny on every
# held-out set, and on luna_tiny's test zone, a world it never saw; the issue-10 targets
# are not met. The earlier multi-world recipe of this file: git show c147a5f:configs/model/v0_tiny_worlds.yaml
seed: 0
model:                       # recommended block: planet_nn.models.config.PRESETS["v0_tiny"]
  name: matchnet
  depth: 18
  width: 0.25
  in_channels: 1
  input_hw: [64, 64]         # 50 m square at 0.78 m/px (the dataset's 224 px squares are resized)
  head_dim: 64
  # Measured on data/luna_tiny (val AUC after 800 steps, README "Measured"): the thesis head
  # (classifier on globally pooled features) 0.50-0.54; classifier on a 2 x 2 grid 0.59;
  # InfoNCE on a 2 x 2 grid 0.76. The shipped model (models/v0_tiny) is the last one.
  pool_grid: 2               # keep a 2 x 2 layout of the final features (global pooling: 1)
  objective: contrastive     # InfoNCE over in-batch negatives; `classifier` is the thesis head
train:
  steps: 4000
  batch_size: 32
  lr: 2.0e-3
  min_lr: 1.0e-5
  warmup_steps: 200
  weight_decay: 0.05
  grad_clip: 1.0
  amp: none                  # bf16 + channels_last is faster on this CPU; see the bench
  channels_last: false
  device: cpu
  threads: 1                 # measured with other jobs on the 2 cores: 5 steps/s with 1 thread
  val_every: 500
  val_batch_size: 64
  ckpt_every: 500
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
  max_val_pairs: null        # every val pair of every world
  val_pairs_per_location: 2  # the worlds' val zones hold 32 locations each
  world_batches: true        # every training batch from one world
  pairs:
    positive_fraction: 0.5   # thesis: 50% exact matches, 50% non-overlapping random squares
    near_fraction: 0.0
    lookalike_fraction: 0.0
    pairs_per_location: 4      # 4 draws of each location per epoch, each augmented anew
  augment:
    enabled: true
