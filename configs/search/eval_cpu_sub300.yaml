# The thesis's 300 m sub-region (4.3.2.2, fig. 4.10) with its 50 queries: the centre of
# luna_cpu's 1.05 km test zone, 2,601 candidates (50 m windows every 5 m), the queries from
# the evaluation-only configs/data/heldout_luna_cpu_sub300.yaml (the sub300 row of eval_cpu.yaml
# has only the 18 luna_cpu test locations that fall there). Grid, search, methods and
# distances are eval_cpu.yaml's.
# python evaluate.py --config configs/search/eval_cpu_sub300.yaml --onnx models/<model>
extends: configs/search/eval_cpu.yaml
dataset: data/heldout_luna_cpu_sub300
out: runs/eval_cpu_sub300
regions:
  - {name: sub300, size_m: 300.0, num_queries: 50}
