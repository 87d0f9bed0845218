# v0 MatchNet, tiny, distilled (issue 10): the recipe of v0_tiny_worlds24.yaml on the same 24
# one-sun worlds, with half of the loss from a teacher's in-batch score rows
# (planet_nn.train.distill): the 4-member ensemble the selection family chose from ten
# candidates (README "Two more seeds of the best recipe"), 24 MB, into one 6 MB network.
# The teacher is an exported folder in runs/ (made by the README's commands); step
# checkpoints every 1,500 steps for a choice on the selection family afterwards.
# python train.py --config configs/model/v0_tiny_distil24.yaml --out runs/v0_distil24
# Measured (README "One network that learns the ensemble"): shipped as models/v0_tiny_distil24;
# better than models/v0_tiny_worlds24 on every held-out set at 5 m, paired, level on the
# unseen world + sun at 10 m; weight 1 (train.distill.weight=1.0) level with 0.5 everywhere.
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
  steps: 12000
  batch_size: 32
  lr: 2.0e-3
  min_lr: 1.0e-5
  warmup_steps: 200
  weight_decay: 0.05
  grad_clip: 1.0
  amp: none                  # bf16 + channels_last is faster on this CPU; see the bench
  channels_last: false
  device: cpu
  threads: 2                 # 6.6 steps/s alone on the 2-core EPYC (5.1-5.3 each with 1 thread, two runs side by side)
  val_every: 500
  val_batch_size: 64
  ckpt_every: 500
  log_every: 10
  best_metric: search_best_n_pct  # pair AUC does not pick the search's checkpoint (README)
  search_val:
    every: 1500              # the search over every val zone of the family (36 candidates each)
  keep_every: 1500
  distill:
    teacher: runs/select_family10/8x1_2x1_4x1_9x1/model
    weight: 0.5              # the other half stays InfoNCE on the labels
    threads: 1
data:
  root:                      # the family's first 24 worlds (generate: README "Many worlds"); the
                            # suite itself may hold more, this recipe trains on these
    - data/luna_worlds_onesun_tiny/w000
    - data/luna_worlds_onesun_tiny/w001
    - data/luna_worlds_onesun_tiny/w002
    - data/luna_worlds_onesun_tiny/w003
    - data/luna_worlds_onesun_tiny/w004
    - data/luna_worlds_onesun_tiny/w005
    - data/luna_worlds_onesun_tiny/w006
    - data/luna_worlds_onesun_tiny/w007
    - data/luna_worlds_onesun_tiny/w008
    - data/luna_worlds_onesun_tiny/w009
    - data/luna_worlds_onesun_tiny/w010
    - data/luna_worlds_onesun_tiny/w011
    - data/luna_worlds_onesun_tiny/w012
    - data/luna_worlds_onesun_tiny/w013
    - data/luna_worlds_onesun_tiny/w014
    - data/luna_worlds_onesun_tiny/w015
    - data/luna_worlds_onesun_tiny/w016
    - data/luna_worlds_onesun_tiny/w017
    - data/luna_worlds_onesun_tiny/w018
    - data/luna_worlds_onesun_tiny/w019
    - data/luna_worlds_onesun_tiny/w020
    - data/luna_worlds_onesun_tiny/w021
    - data/luna_worlds_onesun_tiny/w022
    - data/luna_worlds_onesun_tiny/w023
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
