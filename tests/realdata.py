"""Where the tests find ../shared/realdata, and the skip mark for when it is absent."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PIT = REPO.parent / "shared" / "realdata" / "lroc_tranquillitatis_pit"
PIT_DEM = PIT / "NAC_DTM_TRANQPIT1_E080N0330_257x257+7903+1406.png"
PIT_ORTHO = PIT / "NAC_DTM_TRANQPIT1_M152662021_50CM_1024x1024+31613+5622.png"
needs_pit = pytest.mark.skipif(
    not (PIT_DEM.is_file() and PIT_ORTHO.is_file()),
    reason=f"the real LROC pit pair is not at {PIT} (../shared/realdata absent in this checkout)",
)
