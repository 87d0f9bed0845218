"""Check an exported model folder: ``python export/onnx_validate.py --model DIR [--checkpoint CKPT]``.

The same as ``planet-nn validate``; see ``planet_nn/export/validate.py``.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's planet_nn first

from planet_nn.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(["validate", *sys.argv[1:]]))
