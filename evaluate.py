"""Best-N evaluation of a model against the baselines: ``python evaluate.py --config ... --checkpoint ...``.

The same as ``planet-nn evaluate``; see ``planet_nn/evaluation.py``.
"""

import sys

from planet_nn.cli import main

if __name__ == "__main__":
    sys.exit(main(["evaluate", *sys.argv[1:]]))
