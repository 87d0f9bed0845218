"""A v0 export's weights back as a torch state dict, for models whose checkpoint is gone.

An exported folder (``planet-nn export``) keeps the three graphs and ``model_config.yaml``;
the graphs hold every weight as an ONNX initializer, most under their torch names
(``tower.*`` in ``query_tower.onnx`` for ``query_tower.*``; ``model.*`` in ``map_tower.onnx``
and ``head.onnx``). One kind is not there as trained: the exporter folds each residual
block's ``conv1`` and the ``norm2`` that follows it (eval-mode BatchNorm is affine) into one
convolution with a bias, ``W' = W g / s`` and ``b' = beta - g mu / s``, under a generated name.
The split of ``W'`` into ``W`` and the norm's scale is not recoverable, so the fold is put
back as ``conv1.weight = W'`` and a ``norm2`` that adds ``b'`` and nothing else in eval mode
(weight 1, bias ``b'``, running mean 0, running variance ``1 - eps``). The recovered model
computes what the graphs compute (to float rounding); ``tests/test_models_onnx_weights.py``
checks it against onnxruntime for every shipped v0 model.

Training from it (``train.init_from``) should keep the norms' statistics fixed
(``model.freeze_norm_stats``): in train mode a BatchNorm normalises by its batch, which the
recovered ``norm2`` statistics do not describe. Each fused convolution is found from the
``conv2`` it feeds (``Conv(conv1 + norm2) -> Relu -> Conv(conv2.weight)``), so the result
does not depend on generated names or node order; weights the exporter stored once for
several equal tensors (``Identity`` nodes) are followed. A model with the thesis's classifier
head (``objective: classifier``) keeps its head layers under generated names and is refused
with the first key the graphs do not give (every shipped v0 model is contrastive).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from planet_nn.errors import DataError

# graph file -> (prefix its initializers carry, the prefix of the torch state dict's keys)
GRAPH_PREFIXES = {
    "query_tower": ("tower.", "query_tower."),
    "map_tower": ("model.", ""),
    "head": ("model.", ""),
}


def _torch_key(name: str, prefixes: tuple[str, str]) -> str | None:
    inside, outside = prefixes
    return outside + name[len(inside) :] if name.startswith(inside) else None


def state_dict_from_export(folder: str | Path, model: torch.nn.Module) -> dict[str, torch.Tensor]:
    """The state dict of ``model`` (built from the export's ``model_config.yaml``) filled from
    the graphs in ``folder``; a DataError names a graph that is missing or a key it lacks or
    gives in another shape."""
    import onnx
    from onnx import numpy_helper

    folder = Path(folder)
    state = {k: v.detach().clone() for k, v in model.state_dict().items()}
    norms = torch.nn.modules.batchnorm._BatchNorm
    eps = {name: m.eps for name, m in model.named_modules() if isinstance(m, norms)}
    filled: set[str] = set()

    def put(key: str, value: Any, source: str) -> None:
        tensor = value.clone() if isinstance(value, torch.Tensor) else torch.from_numpy(np.array(value))
        tensor = tensor.to(state[key].dtype)
        want = tuple(state[key].shape)
        if tuple(tensor.shape) != want:
            raise DataError(f"{source}: {key} has shape {tuple(tensor.shape)}, the model config's {want}")
        state[key] = tensor
        filled.add(key)

    for graph_name, prefixes in GRAPH_PREFIXES.items():
        path = folder / f"{graph_name}.onnx"
        if not path.is_file():
            raise DataError(f"{folder} has no {path.name}: not an exported v0 model folder")
        graph = onnx.load(str(path)).graph
        weights = {i.name: numpy_helper.to_array(i) for i in graph.initializer}
        for node in graph.node:  # equal weights are stored once, the others Identity nodes of it
            if node.op_type == "Identity" and node.input[0] in weights:
                weights[node.output[0]] = weights[node.input[0]]
        for name, value in weights.items():
            key = _torch_key(name, prefixes)
            if key in state:
                put(key, value, path.name)
        producer = {out: node for node in graph.node for out in node.output}
        for node in graph.node:
            is_conv = node.op_type == "Conv" and len(node.input) > 1
            key = _torch_key(node.input[1], prefixes) if is_conv else None
            if key is None or not key.endswith(".conv2.weight"):
                continue
            relu = producer.get(node.input[0])
            fused = producer.get(relu.input[0]) if relu is not None and relu.op_type == "Relu" else None
            if fused is None or fused.op_type != "Conv" or len(fused.input) < 3:
                raise DataError(f"{path.name}: the convolution before {key} is not a folded conv1 + norm2")
            block = key[: -len("conv2.weight")]
            put(block + "conv1.weight", weights[fused.input[1]], path.name)
            bias = torch.from_numpy(np.array(weights[fused.input[2]]))
            put(block + "norm2.weight", torch.ones_like(bias), path.name)
            put(block + "norm2.bias", bias, path.name)
            put(block + "norm2.running_mean", torch.zeros_like(bias), path.name)
            put(block + "norm2.running_var", torch.full_like(bias, 1.0 - eps[block + "norm2"]), path.name)
    missing = sorted(k for k in state if k not in filled and not k.endswith("num_batches_tracked"))
    if missing:
        raise DataError(
            f"{folder}: the graphs give no weights for {len(missing)} of the model's keys, first "
            f"{missing[0]}; was it exported from this model config?"
        )
    return state


def model_from_export(folder: str | Path) -> torch.nn.Module:
    """The v0 model of an exported folder, rebuilt from its ``model_config.yaml`` with the
    graphs' weights, in eval mode on the CPU."""
    from planet_nn.config import load_config
    from planet_nn.models.config import ModelConfig
    from planet_nn.models.registry import build_model

    folder = Path(folder)
    config = folder / "model_config.yaml"
    if not config.is_file():
        raise DataError(f"{folder} has no model_config.yaml: not an exported model folder")
    model = build_model(load_config(ModelConfig, config, []))
    model.load_state_dict(state_dict_from_export(folder, model))
    return model.eval()
