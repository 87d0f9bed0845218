# HELD-OUT, evaluation only: the four worlds of heldout_sunsweep_tiny.yaml (the same seeds, so the
# same terrain and locations) with the elevations dealt again, so every world is seen under two
# suns and every elevation band on two worlds: w000-w003 at 54.6, 11.9, 22.5, 36.3 deg (there:
# 28.8, 53.2, 36.6, 13.5). A world's difficulty and its sun's can then be told apart.
extends: configs/data/heldout_sunsweep_tiny.yaml
seed: 580                          # the family's draws: only the suns are drawn in this family
