# The thesis's 300 m sub-region (4.3.2.2, fig. 4.10) with its 50 queries: the centre of
# luna_cpu's 1.05 km test zone, 2,601 candidates (50 m windows every 5 m), the queries from
# the evaluation-only configs/data/heldout_luna_cpu_sub300.yaml (the sub300 row of eval_cpu.yaml
# has only the 18 luna_cpu test locations that fall there). Grid and search as eval_cpu.yaml.
# python evaluate.py --config configs/search/eval_cpu_sub300.yaml --onnx models/<model>
dataset: data/heldout_luna_cpu_sub300
zone: test
out: runs/eval_cpu_sub300
methods: [model, sad, ssd, ncc, random]
grid:
  window_m: 50.0
  step_m: 5.0
search:
  top_n: 100
  nms_radius_m: 10.0
  chunk_rows: 2048
  batch_size: 64
regions:
  - {name: sub300, size_m: 300.0, num_queries: 50}
distances_m: [0.0, 2.5, 5.0, 7.5, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0, 75.0, 100.0]
input_px: 224
overlay_queries: 3
overlay_top_n: 10
seed: 0
index_dir: null
zone_margin_m: null
