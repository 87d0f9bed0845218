# The thesis experiment (4.3.2.2, figs. 4.9 and 4.10) on the CPU-sized thesis zones (issue 11):
# the 1.05 km test zone of configs/data/luna_cpu.yaml, a 300 m sub-region (2,601 candidates;
# only 18 of the test locations lie there, eval_cpu_sub300.yaml has the thesis's 50) and the
# whole zone (40,401 candidates, 300 queries), 50 m windows every 5 m.
# python evaluate.py --config configs/search/eval_cpu.yaml --onnx models/<model>
# Evaluation only: the test zone of luna_cpu is never used for training or tuning.
dataset: data/luna_cpu
zone: test
out: runs/eval_cpu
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
  - {name: zone, size_m: null, num_queries: 300}
distances_m: [0.0, 2.5, 5.0, 7.5, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0, 75.0, 100.0]
input_px: 224
overlay_queries: 3
overlay_top_n: 10
seed: 0
index_dir: null
zone_margin_m: null
