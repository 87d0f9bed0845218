"""Train a Siamese model: ``python train.py --config CONFIG [--out DIR] [--resume] [key=value ...]``.

The same as ``planet-nn train``; under ``torchrun --nproc_per_node N train.py ...`` each
process trains one rank (DDP). See ``planet_nn/train/loop.py``.
"""

import sys

from planet_nn.cli import main

if __name__ == "__main__":
    sys.exit(main(["train", *sys.argv[1:]]))
