# HELD-OUT FAMILY, evaluation only (issue 10 section 3): four unseen worlds drawn INSIDE the
# training ranges, under the training sun: the in-distribution reference over four maps.
# The R@1 target divides each held-out R@1 by an in-distribution one, which
# eval_heldout_tiny.yaml takes from one map (luna_tiny's test zone, a world no many-world
# model trained on). Seeds move that one map's R@1 by a quarter of its value (README "Positives
# half a cell off"), so this family gives the same kind of reference four times: world seeds
# 9030-9033 (training: 0 and 1000-1999), every terrain and sensor value drawn from the one-sun
# training family's ranges (luna_worlds_onesun_tiny.yaml, crater density 0.5x-4x K), the thesis
# sun (30 deg from 90 deg) for map and rover, as that family has. Only the seeds are new.
# configs/search/eval_heldout_family_tiny.yaml reports it beside luna_tiny's test zone.
# planet-nn generate --config configs/data/heldout_inrange_family_tiny.yaml --out data/heldout_inrange_family_tiny --workers 2
extends: configs/data/heldout_world_family_tiny.yaml   # its rig, zone, sizes, artefacts, sensor ranges and sun
seed: 43                           # the family's draws
worlds:
  count: 4
  seed_start: 9030                 # world seeds 9030..9033
  crater_density: [0.5, 4.0]       # x the tiny world's K: the training families' range
