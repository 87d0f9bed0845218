"""Command modules that can answer without torch stay clear of its import (2 s here), so a
mistake is one line at once and a card or an integrity check runs where torch is not."""

from __future__ import annotations

import pytest
from conftest import heavy_imports


@pytest.mark.parametrize(
    "module",
    [
        "planet_nn.export.card_heldout",  # a card is JSON and Markdown
        "planet_nn.export.command",  # flags, --out and the checkpoint path checked first
        "planet_nn.export.validate",  # onnx and onnxruntime; torch only for --checkpoint parity
        "planet_nn.train.command",  # config, run folder and training data checked first
    ],
)
def test_the_command_module_does_not_import_torch(module):
    heavy = heavy_imports(module)
    assert heavy == "[]", f"{module} imports {heavy}"
