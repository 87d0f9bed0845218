"""The config machinery: YAML -> dataclasses, overrides, errors that name the key."""

from __future__ import annotations

import dataclasses

import pytest

from planet_nn.config import config_hash, load_config, require, save_config
from planet_nn.errors import ConfigError


@dataclasses.dataclass
class Inner:
    size_m: float = 50.0  # window side, metres
    names: tuple[str, ...] = ("a",)  # labels

    def __post_init__(self):
        require(self.size_m > 0, f"inner.size_m must be positive, got {self.size_m}")


@dataclasses.dataclass
class Outer:
    seed: int = 0  # random seed
    device: str = "cpu"  # torch device
    inner: Inner = dataclasses.field(default_factory=Inner)  # nested section
    maybe: float | None = None  # optional number


def write(tmp_path, text):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    return p


class TestLoadConfig:
    def test_defaults(self):
        cfg = load_config(Outer, None)
        assert cfg == Outer()

    def test_yaml_and_override(self, tmp_path):
        p = write(tmp_path, "seed: 3\ninner:\n  size_m: 10\n  names: [x, y]\n")
        cfg = load_config(Outer, p, ["inner.size_m=25", "maybe=1.5"])
        assert cfg.seed == 3 and cfg.inner.size_m == 25.0 and cfg.inner.names == ("x", "y")
        assert cfg.maybe == 1.5 and isinstance(cfg.inner.size_m, float)

    def test_unknown_key_names_key_file_and_nearest(self, tmp_path):
        p = write(tmp_path, "inner:\n  siz_m: 10\n")
        with pytest.raises(ConfigError) as exc:
            load_config(Outer, p)
        msg = str(exc.value)
        assert "siz_m" in msg and str(p) in msg and "inner.size_m" in msg

    def test_unknown_override_names_nearest(self):
        with pytest.raises(ConfigError, match="did you mean 'seed'"):
            load_config(Outer, None, ["sed=1"])

    def test_wrong_type(self, tmp_path):
        p = write(tmp_path, "seed: many\n")
        with pytest.raises(ConfigError, match="seed must be an integer"):
            load_config(Outer, p)

    def test_range_check_names_file(self, tmp_path):
        p = write(tmp_path, "inner:\n  size_m: -1\n")
        with pytest.raises(ConfigError, match="positive") as exc:
            load_config(Outer, p)
        assert str(p) in str(exc.value)

    def test_malformed_yaml_has_line(self, tmp_path):
        p = write(tmp_path, "seed: [1, 2\ninner: {\n")
        with pytest.raises(ConfigError, match=r"c.yaml:\d+:\d+: malformed YAML"):
            load_config(Outer, p)

    def test_missing_file(self, tmp_path):
        with pytest.raises(ConfigError, match="does not exist"):
            load_config(Outer, tmp_path / "nope.yaml")

    def test_override_without_equals(self):
        with pytest.raises(ConfigError, match="key=value"):
            load_config(Outer, None, ["seed"])


def test_save_roundtrip_and_hash(tmp_path):
    cfg = load_config(Outer, None, ["seed=7", "inner.names=[p, q]"])
    path = save_config(cfg, tmp_path / "resolved.yaml")
    again = load_config(Outer, path)
    assert again == cfg
    assert config_hash(again) == config_hash(cfg)
    assert config_hash(load_config(Outer, None, ["seed=8"])) != config_hash(cfg)
    assert not list(tmp_path.glob(".*.tmp"))


class TestExtends:
    def write(self, folder, name, text):
        path = folder / name
        path.write_text(text)
        return path

    def test_sections_merge_and_lists_replace_along_a_chain(self, tmp_path):
        self.write(tmp_path, "a.yaml", "seed: 1\ndevice: cuda\ninner: {size_m: 5, names: [x, y]}\n")
        self.write(tmp_path, "b.yaml", f"extends: {tmp_path / 'a.yaml'}\ninner: {{names: [z]}}\n")
        c = self.write(tmp_path, "c.yaml", f"extends: {tmp_path / 'b.yaml'}\nseed: 2\n")
        cfg = load_config(Outer, c, ["maybe=0.5"])
        assert (cfg.seed, cfg.device, cfg.inner.size_m, cfg.inner.names, cfg.maybe) == (
            2,
            "cuda",
            5.0,
            ("z",),
            0.5,
        )

    def test_a_cycle_or_a_missing_parent_is_refused(self, tmp_path):
        a = self.write(tmp_path, "a.yaml", f"extends: {tmp_path / 'b.yaml'}\n")
        self.write(tmp_path, "b.yaml", f"extends: {a}\n")
        with pytest.raises(ConfigError, match="makes a cycle"):
            load_config(Outer, a)
        gone = self.write(tmp_path, "d.yaml", "extends: nowhere/e.yaml\n")
        with pytest.raises(ConfigError, match="does not exist"):
            load_config(Outer, gone)
        bad = self.write(tmp_path, "f.yaml", "extends: [a.yaml]\n")
        with pytest.raises(ConfigError, match="must name one config file"):
            load_config(Outer, bad)

    def test_the_dense_thesis_set_is_eval_cpu_with_its_own_data_and_region(self):
        from planet_nn.config import read_yaml
        from planet_nn.search.config import EvalConfig

        dense = load_config(EvalConfig, "configs/search/eval_cpu_sub300.yaml")
        whole = load_config(EvalConfig, "configs/search/eval_cpu.yaml")
        assert "extends" not in read_yaml("configs/search/eval_cpu_sub300.yaml")
        assert dense.dataset != whole.dataset and [r.name for r in dense.regions] == ["sub300"]
        same = ("grid", "search", "methods", "distances_m", "seed", "input_px", "zone")
        assert all(getattr(dense, k) == getattr(whole, k) for k in same)


@pytest.mark.parametrize("kind", ["model", "search"])
def test_every_shipped_config_loads(kind):
    """A key misspelt in a shipped recipe or evaluation fails here, not an hour into a run."""
    from pathlib import Path

    from planet_nn.evaluation_sets import EvalSetsConfig, is_sets_config
    from planet_nn.search.config import EvalConfig
    from planet_nn.train.config import RunConfig

    paths = sorted((Path(__file__).resolve().parents[1] / "configs" / kind).glob("*.yaml"))
    assert len(paths) >= 8
    for path in paths:
        if kind == "model":
            cls = RunConfig
        else:
            cls = EvalSetsConfig if is_sets_config(str(path)) else EvalConfig
        assert load_config(cls, path) is not None, path
