# The any-heading fine-tune (v0_tiny_finetune_anyheading.yaml, shipped as
# models/v0_tiny_finetune_anyheading) with twice the worlds and twice the steps (issue 10): the
# same start (the previous default's ONNX export), teacher, rate and turned pairs, on the
# any-heading family's first 16 worlds for 4,000 steps. The question: is what 2,000 steps on 8
# worlds left unlearnt (heading alignment still helps it) a matter of variety and time?
# planet-nn generate --config configs/data/luna_worlds_anyheading_tiny.yaml --out data/luna_worlds_anyheading_tiny --workers 2
# python train.py --config configs/model/v0_tiny_finetune_anyheading16.yaml --out runs/finetune_anyheading16
extends: configs/model/v0_tiny_finetune_anyheading.yaml
train:
  steps: 4000
  keep_every: 1000                 # four checkpoints to choose from
data:
  root:
    - data/luna_worlds_anyheading_tiny/w000
    - data/luna_worlds_anyheading_tiny/w001
    - data/luna_worlds_anyheading_tiny/w002
    - data/luna_worlds_anyheading_tiny/w003
    - data/luna_worlds_anyheading_tiny/w004
    - data/luna_worlds_anyheading_tiny/w005
    - data/luna_worlds_anyheading_tiny/w006
    - data/luna_worlds_anyheading_tiny/w007
    - data/luna_worlds_anyheading_tiny/w008
    - data/luna_worlds_anyheading_tiny/w009
    - data/luna_worlds_anyheading_tiny/w010
    - data/luna_worlds_anyheading_tiny/w011
    - data/luna_worlds_anyheading_tiny/w012
    - data/luna_worlds_anyheading_tiny/w013
    - data/luna_worlds_anyheading_tiny/w014
    - data/luna_worlds_anyheading_tiny/w015
