"""Dataclass configs loaded from YAML, with ``key=value`` command-line overrides.

Each room defines its own config dataclasses (``planet_nn/world/config.py`` and so on),
with a default and a comment on every field. This module turns YAML into them:

- an unknown or mistyped key is a :class:`ConfigError` naming the key, the file and the
  nearest valid key;
- a value of the wrong type is an error naming the key and the expected type; a NaN or
  infinite number is refused in every float field;
- numbers are read the way a user writes them: ``1e-3`` is a float (YAML 1.1, which PyYAML
  follows, would read it as a string);
- an item of a list of sections is addressed as ``regions[0].num_queries=5``;
- ``extends: other.yaml`` starts a file from another one (:func:`read_yaml`);
- a dataclass may check its own ranges in ``__post_init__`` with :func:`require`;
- :func:`save_config` writes the resolved config beside an output, atomically.

Degrees appear only in YAML (field names end in ``_deg``); code converts to radians.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import math
import os
import re
import types
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

from planet_nn.errors import ConfigError, InputError
from planet_nn.fileio import atomic_open

T = TypeVar("T")
REPO_ROOT = Path(__file__).resolve().parents[1]


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads ``1e-3`` and ``2E5`` as floats (YAML 1.2 and Python do)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def yaml_load(text: str) -> Any:
    """Parse YAML text safely, reading scientific notation as numbers."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)


def resolve_path(path: str, what: str) -> Path:
    """A config-referenced file: as given (cwd-relative or absolute), else from the repo root."""
    p = Path(path)
    if p.is_file():
        return p
    if not p.is_absolute() and (REPO_ROOT / p).is_file():
        return REPO_ROOT / p
    raise ConfigError(f"{what} file {path!r} does not exist (looked in the cwd and in {REPO_ROOT})")


def require(condition: bool, message: str) -> None:
    """Raise :class:`ConfigError` with ``message`` unless ``condition`` holds."""
    if not condition:
        raise ConfigError(message)


def load_config(cls: type[T], path: str | os.PathLike | None, overrides: Iterable[str] = ()) -> T:
    """Build ``cls`` from a YAML file (or from defaults when ``path`` is None) plus overrides.

    ``overrides`` are strings like ``"train.epochs=3"``; the value is parsed as YAML.
    """
    source = str(path) if path is not None else "<defaults>"
    data: dict[str, Any] = {}
    if path is not None:
        data = read_yaml(path)
    for item in overrides:
        keys, value = parse_override(item)
        _set_dotted(cls, data, keys, value, source=f"override {item!r}")
    return from_dict(cls, data, source=source)


EXTENDS_KEY = "extends"  # a config file's top-level key naming the file it starts from


def read_yaml(path: str | os.PathLike, _chain: tuple[Path, ...] = ()) -> dict[str, Any]:
    """Read a YAML mapping; a missing file, bad syntax or a non-mapping is a ConfigError.

    ``extends: other.yaml`` at the top starts from that file (cwd-relative, else from the
    repo root) and lays this file's keys over it: sections merge key by key, lists and
    values replace. Chains are followed; a cycle is a ConfigError.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {path} does not exist; check the path")
    try:
        data = yaml_load(path.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
        problem = getattr(exc, "problem", None) or "invalid YAML"
        raise ConfigError(f"{where}: malformed YAML ({problem}); fix the syntax") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of keys at the top, got {type(data).__name__}")
    parent = data.pop(EXTENDS_KEY, None)
    if parent is None:
        return data
    if not isinstance(parent, str) or not parent:
        raise ConfigError(f"{path}: {EXTENDS_KEY} must name one config file, got {parent!r}")
    chain = (*_chain, path.resolve())
    parent_path = resolve_path(parent, f"{path}: {EXTENDS_KEY}")
    if parent_path.resolve() in chain:
        names = " -> ".join(str(p) for p in (*chain, parent_path.resolve()))
        raise ConfigError(f"{path}: {EXTENDS_KEY} makes a cycle ({names}); break it")
    return merge_sections(read_yaml(parent_path, chain), data)


def merge_sections(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``over`` laid on it: mappings merge recursively, anything else replaces."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge_sections(dict(out[key]), value)
        else:
            out[key] = value
    return out


def parse_override(item: str) -> tuple[list[str], Any]:
    """Split ``"a.b[0].c=value"`` into (["a", "b", "[0]", "c"], parsed value)."""
    if "=" not in item:
        raise ConfigError(f"override {item!r} must look like key=value, e.g. train.epochs=3")
    key, raw = item.split("=", 1)
    keys = []
    for part in key.strip().split("."):
        m = _KEY_PART.fullmatch(part)
        if not m:
            raise ConfigError(f"override {item!r} has an empty or malformed key part {part!r}")
        keys.append(m.group(1))
        keys.extend(f"[{i}]" for i in re.findall(r"\[(\d+)\]", m.group(2)))
    try:
        value = yaml_load(raw) if raw.strip() else ""
    except yaml.YAMLError:
        value = raw
    return keys, value


def parse_shard(text: str) -> tuple[int, int]:
    """``--shard K/N`` -> (K, N): the part K (from 0) of N; an InputError unless N >= 1, 0 <= K < N."""
    try:
        k_s, n_s = text.split("/")
        k, n = int(k_s), int(n_s)
    except ValueError:
        raise InputError(f"--shard must look like K/N with integers, e.g. 0/4; got {text!r}") from None
    if n < 1:
        raise InputError(f"--shard {text} (K/N): the shard count N must be at least 1")
    if not 0 <= k < n:
        raise InputError(f"--shard {text} (K/N): K must be in 0..{n - 1} (shards are numbered from 0)")
    return k, n


def from_dict(cls: type[T], data: Mapping[str, Any], source: str = "<dict>", prefix: str = "") -> T:
    """Recursively build dataclass ``cls`` from a mapping, checking keys and types."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: {prefix.rstrip('.') or 'config'} must be a mapping, got {data!r}")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for key, value in data.items():
        if key not in fields:
            raise ConfigError(_unknown_key_message(source, prefix, key, fields))
        kwargs[key] = _coerce(hints[key], value, source, f"{prefix}{key}")
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def to_dict(cfg: Any) -> dict[str, Any]:
    """A dataclass config as plain Python (lists for tuples), ready for YAML or JSON.

    Keys a class lists in ``LATER_DEFAULTS`` (added after configs were hashed) are left out
    while at their default, so older configs keep their dict and hash; so are those of a
    nested section's class (``WorldConfig.terrain``'s).
    """
    d = json.loads(json.dumps(dataclasses.asdict(cfg), default=str))
    _drop_later_defaults(cfg, d)
    return d


def _drop_later_defaults(cfg: Any, d: dict[str, Any]) -> None:
    """Remove from ``d`` (``cfg`` as a dict) each later key at its default, section by section."""
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if dataclasses.is_dataclass(value) and isinstance(d.get(f.name), dict):
            _drop_later_defaults(value, d[f.name])
    for key, default in getattr(type(cfg), "LATER_DEFAULTS", {}).items():
        if key in d and d[key] == default:
            d.pop(key)


def save_config(cfg: Any, path: str | os.PathLike) -> Path:
    """Write the resolved config as YAML to ``path``, atomically."""
    with atomic_open(path, "w") as f:
        yaml.safe_dump(to_dict(cfg), f, sort_keys=False)
    return Path(path)


def config_hash(cfg: Any, exclude: Iterable[str] = ()) -> str:
    """A short sha256 of the config's canonical JSON; top-level keys in ``exclude`` skipped."""
    d = to_dict(cfg)
    for key in exclude:
        d.pop(key, None)
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


# ----------------------------------------------------------------------------- internals

_KEY_PART = re.compile(r"([^\[\]]+)((?:\[\d+\])*)")  # "regions[0]" -> "regions", "[0]"


def _unknown_key_message(source: str, prefix: str, key: str, fields: Mapping[str, Any]) -> str:
    near = difflib.get_close_matches(str(key), list(fields), n=1, cutoff=0.5)
    hint = f"; did you mean '{prefix}{near[0]}'?" if near else f"; valid keys: {', '.join(fields)}"
    return f"{source}: unknown key '{prefix}{key}'{hint}"


def _default_instance(cls: type) -> Any:
    """``cls()`` for the defaults of absent lists, or None when ``cls`` has no valid default
    (e.g. a config whose list must not be empty): an override must not fail on that."""
    if not dataclasses.is_dataclass(cls):
        return None
    try:
        return cls()
    except ConfigError:
        return None


def _set_dotted(cls: type, data: dict, keys: list[str], value: Any, source: str) -> None:
    """Set ``data[k0][k1]... = value``, checking each key against the dataclass fields.

    A key ``"[i]"`` indexes the list above it; a list absent from ``data`` starts as the
    dataclass default, so ``regions[0].num_queries=5`` changes one item and keeps the rest.
    """
    node: Any = data
    node_cls: Any = cls
    default: Any = _default_instance(cls)
    prefix = ""
    for i, key in enumerate(keys):
        last = i == len(keys) - 1
        if key.startswith("["):
            index = int(key[1:-1])
            where = prefix.rstrip(".")
            if not isinstance(node, list):
                raise ConfigError(f"{source}: {where} is not a list; drop the [{index}]")
            if index >= len(node):
                raise ConfigError(f"{source}: {where} has {len(node)} items, so [{index}] does not exist")
            prefix = f"{where}[{index}]."
            default = None
            if last:
                node[index] = value
            elif not isinstance(node[index], dict):
                node[index] = {}
            node = node[index]
            continue
        if not isinstance(node, dict):
            raise ConfigError(f"{source}: {prefix.rstrip('.')} is not a section; cannot set {key!r} in it")
        hint: Any = None
        if node_cls is not None and dataclasses.is_dataclass(node_cls):
            fields = {f.name: f for f in dataclasses.fields(node_cls)}
            if key not in fields:
                raise ConfigError(_unknown_key_message(source, prefix, key, fields))
            hint = typing.get_type_hints(node_cls)[key]
            node_cls = _dataclass_in(hint)
        else:
            node_cls = None
        child_default = getattr(default, key, None) if default is not None else None
        if last:
            node[key] = value
        else:
            child = node.get(key)
            if keys[i + 1].startswith("["):
                if hint is not None and typing.get_origin(hint) not in (list, tuple):
                    raise ConfigError(f"{source}: {prefix}{key} is not a list; drop the {keys[i + 1]}")
                if not isinstance(child, list):
                    base = child_default if isinstance(child_default, (list, tuple)) else []
                    child = [to_dict(x) if dataclasses.is_dataclass(x) else x for x in base]
                    node[key] = child
            elif not isinstance(child, dict):
                child = {}
                node[key] = child
            node = child
        default = child_default
        prefix += f"{key}."


def _dataclass_in(hint: Any) -> type | None:
    if dataclasses.is_dataclass(hint):
        return hint
    for arg in typing.get_args(hint):
        if dataclasses.is_dataclass(arg):
            return arg
    return None


def _coerce(hint: Any, value: Any, source: str, key: str) -> Any:
    """Check ``value`` against type ``hint``; convert lists to tuples and ints to floats."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if hint is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(arg, value, source, key)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{source}: {key} has an invalid value")
    if dataclasses.is_dataclass(hint):
        return from_dict(hint, value or {}, source, prefix=f"{key}.")
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"{source}: {key} must be one of {list(args)}, got {value!r}")
        return value
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{source}: {key} must be a list, got {value!r}")
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise ConfigError(f"{source}: {key} must have {len(args)} items, got {value!r}")
            return tuple(
                _coerce(a, v, source, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True))
            )
        item = args[0] if args else Any
        items = [_coerce(item, v, source, f"{key}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{source}: {key} must be a mapping, got {value!r}")
        vt = args[1] if args else Any
        return {str(k): _coerce(vt, v, source, f"{key}.{k}") for k, v in value.items()}
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{source}: {key} must be true or false, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{source}: {key} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{source}: {key} must be a finite number, got {value}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{source}: {key} must be an integer, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{source}: {key} must be a string, got {value!r}")
        return value
    return value
