"""Command lines of the search room: one-line errors and exit 2 on bad input, a real round trip."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planet_nn.base.mapgeo import MapGeo
from planet_nn.cli import main as cli_main
from planet_nn.fileio import save_image_atomic

ROOT = Path(__file__).resolve().parents[1]


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=ROOT, timeout=120)


def index_cli(*args: str) -> subprocess.CompletedProcess:
    return run("-m", "planet_nn.cli", "index", *args)


def index_main(argv: list[str]) -> int:
    return cli_main(["index", *argv])


@pytest.fixture(scope="module")
def map_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("map")
    rng = np.random.default_rng(0)
    image = (rng.random((100, 100)) * 255).astype(np.uint8)
    save_image_atomic(d / "map.png", image)
    MapGeo(x_min_m=0.0, y_max_m=100.0, res_m=1.0, width_px=100, height_px=100).save(d / "map.json")
    save_image_atomic(d / "small.png", image[:30, :30])
    MapGeo(x_min_m=0.0, y_max_m=30.0, res_m=1.0, width_px=30, height_px=30).save(d / "small.json")
    save_image_atomic(d / "query.png", image[20:70, 30:80])  # the window centred at (55, 55)
    save_image_atomic(d / "query_small.png", image[:20, :20])
    return d, image


def build_args(d: Path, *extra: str) -> list[str]:
    return ["build", "--map", str(d / "map.png"), "--scorer", "ncc", "--input-px", "50", "--quiet", *extra]


def build(d: Path, *extra: str) -> subprocess.CompletedProcess:
    return index_cli(*build_args(d, *extra))


def build_here(d: Path, *extra: str) -> None:
    """The successful builds run in this process (a subprocess costs a torch import)."""
    assert index_main(build_args(d, *extra)) == 0


def test_build_query_roundtrip_and_parts(map_files, capsys):
    d, _ = map_files
    build_here(d, "--step-m", "5", "--out", str(d / "idx.npz"))
    assert json.loads(capsys.readouterr().out)["candidates"] == 121
    q = index_cli(
        "query", "--map", str(d / "map.png"), "--index", str(d / "idx.npz"), "--query", str(d / "query.png"),
        "--top", "3", "--score-map", str(d / "scores.png"),
    )  # fmt: skip
    assert q.returncode == 0, q.stderr
    top = json.loads(q.stdout)["top"]
    assert top[0][:2] == [55.0, 55.0] and top[0][2] == pytest.approx(1.0, abs=1e-5)
    assert (d / "scores.png").stat().st_size > 0
    for k in range(2):
        build_here(d, "--shard", f"{k}/2", "--out", str(d / f"part{k}.npz"))
    capsys.readouterr()
    assert (
        index_main(["merge", str(d / "part1.npz"), str(d / "part0.npz"), "--out", str(d / "merged.npz")]) == 0
    )
    assert json.loads(capsys.readouterr().out)["candidates"] == 121
    a, b = np.load(d / "idx.npz"), np.load(d / "merged.npz")
    assert np.array_equal(a["proj"], b["proj"]) and str(a["fingerprint"]) == str(b["fingerprint"])
    assert index_main(build_args(d, "--shard", "2/2", "--out", str(d / "x.npz"))) == 2  # K must be < N
    assert "K/N" in capsys.readouterr().err


def test_step_of_zero(map_files, one_line_error):
    d, _ = map_files
    one_line_error(build(d, "--step-m", "0", "--out", str(d / "x.npz")), "step")
    assert not (d / "x.npz").exists()


def test_map_smaller_than_one_window(map_files, one_line_error):
    d, _ = map_files
    p = index_cli("build", "--map", str(d / "small.png"), "--input-px", "50", "--out", str(d / "x.npz"))
    one_line_error(p, "smaller than one 50 m window")


def test_region_outside_the_map(map_files, one_line_error):
    d, _ = map_files
    one_line_error(build(d, "--region", "200,200,300,300", "--out", str(d / "x.npz")), "outside the map")


def test_corrupt_index(map_files, one_line_error):
    d, _ = map_files
    build_here(d, "--out", str(d / "bad.npz"))
    data = bytearray((d / "bad.npz").read_bytes())
    data[len(data) // 2] ^= 0x55
    (d / "bad.npz").write_bytes(bytes(data))
    q = index_cli(
        "query", "--map", str(d / "map.png"), "--index", str(d / "bad.npz"), "--query", str(d / "query.png")
    )
    one_line_error(q, "corrupt")


def test_stale_index_from_another_scorer(map_files, one_line_error):
    d, _ = map_files
    build_here(d, "--out", str(d / "ncc.npz"))
    q = index_cli(
        "query",
        "--map",
        str(d / "map.png"),
        "--index",
        str(d / "ncc.npz"),
        "--query",
        str(d / "query.png"),
        "--scorer",
        "sad",
    )
    one_line_error(q, "another model, map or grid")


def test_query_of_the_wrong_size(map_files, one_line_error):
    d, _ = map_files
    build_here(d, "--out", str(d / "ok.npz"))
    q = index_cli(
        "query",
        "--map",
        str(d / "map.png"),
        "--index",
        str(d / "ok.npz"),
        "--query",
        str(d / "query_small.png"),
    )
    one_line_error(q, "query has shape")


def test_evaluate_cli_bad_input(tmp_path, one_line_error):
    cfg = str(ROOT / "configs" / "search" / "eval_tiny.yaml")
    one_line_error(run("-m", "planet_nn.cli", "evaluate", "--config", cfg, "grid.step_m=0"), "step_m")
    one_line_error(run("evaluate.py", "--config", cfg), "--checkpoint")
    p = run(
        "-m", "planet_nn.cli", "evaluate", "--config", cfg, f"dataset={tmp_path / 'none'}", "methods=[ncc]"
    )
    assert p.returncode == 2 and p.stderr.startswith("error: ") and len(p.stderr.strip().splitlines()) == 1
