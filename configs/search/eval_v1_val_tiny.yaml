# v1 evaluation on the tiny dataset's VAL zone: for choosing settings only, never for reporting
# (report configs/search/eval_v1_tiny.yaml, the test zone). 120 m zone, fixed heading:
# the rover's 4 views against twin-world views, first pass over pre-rendered candidates,
# first pass + offset and hybrid search; v0 (--v0-model) and the baselines on the same queries.
# python evaluate.py --config configs/search/eval_v1_val_tiny.yaml --checkpoint V1.pt --v0-model models/v0_tiny
dataset: data/luna_tiny
zone: val
out: runs/eval_v1_tiny_val
methods: [model, sad, ssd, ncc, random]   # model = the v1 rows; the baselines as in eval_tiny.yaml
grid:                                     # the orbital grid of v0 and the baselines
  window_m: 50.0
  step_m: 5.0
search:
  top_n: 100
  nms_radius_m: 10.0
  chunk_rows: 2048
  batch_size: 32
regions:                                  # the whole zone: rover locations lie in its inner 70 m
  - {name: zone, size_m: null, num_queries: 50}
distances_m: [0.0, 2.5, 5.0, 7.5, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0]
input_px: 224
overlay_queries: 3
overlay_top_n: 10
seed: 0
index_dir: null
zone_margin_m: null
v0_model: null                            # or --v0-model models/v0_tiny
v1:
  candidates: null                        # null = OUT/candidates_test.npz, rendered here if absent
  step_m: 2.0                             # density d of the first pass (35 x 35 = 1225 candidates)
  part_size: 64
  hybrid:
    density_step_m: 2.0                   # unused: the first pass reads the candidate file
    top_n: 5                              # first-pass candidates refined
    ring_m: 2.0
    ring_points: 4                        # 1 + 4 renders per proximity step
    max_iterations: 5
    min_improvement: 1.0e-4
    max_offset_m: 30.0
    start_nms_m: 6.0                      # refine 5 distinct places, not 5 neighbours of one
  hybrid_queries: null                    # all queries
  tracks_queries: 3

