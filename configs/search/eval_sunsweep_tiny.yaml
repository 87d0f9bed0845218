# Where the light breaks a model (issue 10): the in-distribution test zone beside four unseen
# worlds of the tiny world's crater density, each under one sun from the east at 13.5, 28.8,
# 36.6 or 53.2 deg (configs/data/heldout_sunsweep_tiny.yaml), and the same worlds with the
# elevations dealt again (heldout_sunsweep_b_tiny.yaml), sliced by sun elevation.
# python evaluate.py --config configs/search/eval_sunsweep_tiny.yaml --onnx MODEL
# Datasets: planet-nn generate --config configs/data/heldout_sunsweep_tiny.yaml --out data/heldout_sunsweep_tiny
# (and the same for heldout_sunsweep_b_tiny)
base: configs/search/eval_tiny.yaml
base_overrides: ["sun_align=true", "methods=[model, ncc, random]"]
out: runs/eval_sunsweep_tiny
num_queries: 200                      # per set, unless the set says
sets:
  - {name: in-distribution (luna_tiny test), dataset: data/luna_tiny, zone: test}
  - {name: unseen worlds under the sun swept, dataset: data/heldout_sunsweep_tiny, zone: test, num_queries: 800}
  - {name: "the same worlds, suns dealt again", dataset: data/heldout_sunsweep_b_tiny, zone: test, num_queries: 800}
sun_bins_deg: [10.0, 20.0, 30.0, 40.0, 50.0, 60.0]
