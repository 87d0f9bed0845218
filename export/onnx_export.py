"""Export a checkpoint to ONNX: ``python export/onnx_export.py --checkpoint CKPT --out DIR``.

The same as ``planet-nn export``; see ``planet_nn/export/onnx.py``.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's planet_nn first

from planet_nn.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(["export", *sys.argv[1:]]))
