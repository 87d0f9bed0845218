# The default trained on from its own export on rovers at any heading (issue 10): the recipe of
# v0_tiny_finetune_rot12.yaml (init_from the default's ONNX, norm statistics kept, 2,000 steps
# at a tenth of the learning rate, pairs turned together up to 12 deg, the default as teacher)
# on the any-heading family's 8 worlds, where each rover's camera square lies at its own angle
# in the north-up query. The question: can the default become indifferent to the square's
# angle, so that a search may turn both sides by any angle (heading alignment without bins;
# sun_align_rotation: exact) without showing it a square it never saw (README "Rovers that do
# not face north", "Turning by the exact sun angle")?
# planet-nn generate --config configs/data/luna_worlds_anyheading_tiny.yaml --out data/luna_worlds_anyheading_tiny --workers 2
# python train.py --config configs/model/v0_tiny_finetune_anyheading.yaml --out runs/finetune_anyheading
extends: configs/model/v0_tiny_finetune_rot12.yaml
train:
  keep_every: 1000                 # two checkpoints to choose from (1,000 and 2,000 steps)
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
