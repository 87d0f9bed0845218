# v0 MatchNet, tiny, on the thesis zones, with hard negatives mined from the map (issue 11):
# configs/model/v0_cpu.yaml plus data.hard_negatives. From epoch 1 on, every epoch starts by
# scoring each train location's query against the train zone's map on a 10 m grid (about
# 44,000 windows) and keeping the 8 best-scoring windows that do not overlap its square;
# every positive pair then carries one of them as an extra InfoNCE negative for its query.
# The ablation against the v0_cpu recipe (same data, steps and seed; random negatives only):
# python train.py --config configs/model/v0_cpu_mined.yaml --out runs/v0_cpu_mined data.train_shards=150 train.threads=2
# (README "Thesis scale": those runs picked best.pt by val AUC, before v0_cpu.yaml's search validation)
extends: configs/model/v0_cpu.yaml
data:
  hard_negatives:
    start_epoch: 1           # epoch 0 on random negatives: an untrained model mines noise
    every_epochs: 1
    grid_m: 10.0
    top_k: 8
