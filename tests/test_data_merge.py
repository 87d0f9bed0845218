"""Many machines: the SLURM array script as real processes, then ``planet-nn merge-shards``."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from test_data_generate import REPO, SMALL, TINY

from planet_nn.data import shards

SCRIPT = REPO / "scripts" / "slurm" / "generate_array.sbatch"
# One zone, 3 shards of 2 locations, rendered by an array of 3 tasks
ONE_ZONE = [*SMALL, "zones={val: 6}"]
PARTS = 3


def cli(*args, timeout=300):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "planet_nn.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, cwd=REPO)


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """(array folder, one-process folder): the array script's body run as PARTS concurrent
    processes with SLURM's variables set, and a plain one-process generate of the same config."""
    base = tmp_path_factory.mktemp("merge")
    array, single = base / "array", base / "single"
    env = {
        **os.environ,
        "CONFIG": TINY,
        "OUT": str(array),
        "SLURM_ARRAY_TASK_COUNT": str(PARTS),
        "SLURM_ARRAY_TASK_MIN": "0",
        "PLANET_NN": f"{sys.executable} -m planet_nn.cli",
    }
    tasks = [
        subprocess.Popen(
            ["bash", str(SCRIPT), *ONE_ZONE],
            env={**env, "SLURM_ARRAY_TASK_ID": str(k)},
            cwd=REPO,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for k in range(PARTS)
    ]
    for k, task in enumerate(tasks):
        out, err = task.communicate(timeout=600)
        assert task.returncode == 0, f"task {k}: {err[-2000:]}"
        assert f"task {k} of {PARTS}" in err
    proc = cli("generate", "--config", TINY, "--out", str(single), "--quiet", *ONE_ZONE)
    assert proc.returncode == 0, proc.stderr
    return array, single


@pytest.mark.slow
def test_array_merges_into_the_one_process_dataset(made):
    """Every task rendered its own shard; merged, the folder is the one-process dataset: the
    same shard and zone-file bytes and the same manifest.json, and it loads for training."""
    from planet_nn.data.datasets import PairDataset
    from planet_nn.data.pairs import PairConfig
    from planet_nn.data.roots import training_roots

    array, single = made
    parts = [json.loads((array / f"manifest.{k}-of-{PARTS}.json").read_text()) for k in range(PARTS)]
    assert [sorted(e["number"] for e in m["shards"].values()) for m in parts] == [[0], [1], [2]]
    assert not (array / "manifest.json").exists()
    proc = cli("merge-shards", str(array))
    assert proc.returncode == 0, proc.stderr
    assert "3 shards (6 locations) of 3 parts" in proc.stdout
    merged = json.loads((array / "manifest.json").read_text())
    assert merged == json.loads((single / "manifest.json").read_text())
    for rel in [e["path"] for e in merged["shards"].values()] + list(merged["files"]):
        assert (array / rel).read_bytes() == (single / rel).read_bytes(), rel
    assert cli("merge-shards", str(array)).returncode == 0  # merging again changes nothing
    assert json.loads((array / "manifest.json").read_text()) == merged
    assert training_roots(str(array)) == [array]
    zone = shards.load_zone(array, "val")
    np.testing.assert_array_equal(zone.index, np.arange(6))
    pair = PairDataset(zone, "v0", PairConfig(), (64, 64), seed=0)[0]
    assert all(np.isfinite(np.asarray(v, dtype=float)).all() for v in pair.values() if hasattr(v, "shape"))


@pytest.mark.slow
@pytest.mark.parametrize(
    "damage, words",
    [
        ("drop part", ["manifest.1-of-3.json is missing", "--shard 1/3"]),
        ("flip shard byte", ["val/shard_00002.npz", "sha256", "--shard 2/3"]),
        ("other config", ["manifest.0-of-3.json", "different configs"]),
        ("forget shard", ["shard val/1", "in no manifest", "--shard 1/3"]),
        ("other split", ["different splits"]),
    ],
)
def test_merge_refuses_with_one_line(made, tmp_path, damage, words, one_line_error):
    copy = tmp_path / "d"
    shutil.copytree(made[0], copy)
    (copy / "manifest.json").unlink(missing_ok=True)
    part = {k: copy / f"manifest.{k}-of-{PARTS}.json" for k in range(PARTS)}
    if damage == "drop part":
        part[1].unlink()
    elif damage == "flip shard byte":
        shard = copy / "val" / "shard_00002.npz"
        data = bytearray(shard.read_bytes())
        data[len(data) // 2] ^= 0xFF
        shard.write_bytes(bytes(data))
    elif damage == "other config":
        m = json.loads(part[0].read_text())
        part[0].write_text(json.dumps({**m, "config_hash": "0" * 16}))
    elif damage == "forget shard":
        m = json.loads(part[1].read_text())
        part[1].write_text(json.dumps({**m, "shards": {}}))
    elif damage == "other split":
        shutil.copy(part[0], copy / "manifest.0-of-2.json")
    one_line_error(cli("merge-shards", str(copy)), *words)
    assert not (copy / "manifest.json").exists()


def test_a_part_starting_beside_another_is_not_refused(tmp_path):
    """A task may list the shared folder while another is writing its configs: the temporary
    files of atomic writes are not a foreign folder, anything else still is."""
    from planet_nn.data.plan import prepare_root
    from planet_nn.errors import DataError

    def save(root):
        (root / "config.yaml").write_text("seed: 0\n")

    root = tmp_path / "d"
    root.mkdir()
    (root / ".config.yaml.k2x9.tmp").write_text("half")
    (root / ".dataset.json.a1b2.tmp").write_text("")
    prepare_root(root, "abc", save)
    assert json.loads((root / "dataset.json").read_text())["config_hash"] == "abc"
    other = tmp_path / "e"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(DataError, match="not empty"):
        prepare_root(other, "abc", save)
