# Model selection on the val zones of the one-sun training family (never a held-out set): the
# first 16 worlds of configs/data/luna_worlds_onesun_tiny.yaml, which every model trained on the
# family's first 16 or more worlds has trained on (their train zones) and validated on (these
# zones). 80 m val zones: 36 candidates at 5 m, 32 locations each.
# python evaluate.py --config configs/search/eval_val_onesun_tiny.yaml --checkpoint RUN/best.pt
base: configs/search/eval_tiny.yaml
base_overrides: ["sun_align=true", "methods=[model, ncc, random]"]
out: runs/eval_val_onesun_tiny
num_queries: 512                      # 32 per world
sets:
  - name: one-sun family val zones (w000-w015)
    dataset: data/luna_worlds_onesun_tiny
    zone: val
    members: [w000, w001, w002, w003, w004, w005, w006, w007, w008, w009, w010, w011, w012, w013, w014, w015]
sun_bins_deg: [10.0, 20.0, 40.0, 60.0]
