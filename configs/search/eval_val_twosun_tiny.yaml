# Model selection on the val zones of the two-sun training family (never a held-out set):
# configs/data/luna_worlds_twosun_tiny.yaml's 24 worlds, the terrain of the one-sun family's
# w000-w023 (where v0_tiny_worlds24 and v0_tiny_twosun24 both trained) under a sun per world and
# a rover sun near it (21-54 deg), so its slice by sun elevation shows where a model's light
# breaks on places it knows. 80 m val zones: 36 candidates at 5 m, 32 locations each.
# python evaluate.py --config configs/search/eval_val_twosun_tiny.yaml --onnx MODEL
base: configs/search/eval_tiny.yaml
base_overrides: ["sun_align=true", "methods=[model, ncc, random]"]
out: runs/eval_val_twosun_tiny
num_queries: 768                      # 32 per world
sets:
  - name: two-sun family val zones (w000-w023)
    dataset: data/luna_worlds_twosun_tiny
    zone: val
    members: [w000, w001, w002, w003, w004, w005, w006, w007, w008, w009, w010, w011, w012, w013, w014, w015, w016, w017, w018, w019, w020, w021, w022, w023]
sun_bins_deg: [20.0, 30.0, 40.0, 50.0, 60.0]
