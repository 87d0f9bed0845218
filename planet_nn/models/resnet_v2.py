"""Pre-activation ResNet (He et al. 2016, "ResNet v2") in plain torch.

Each block normalises and activates *before* its convolutions, and the shortcut adds raw
(un-normalised) tensors; one final norm + ReLU precedes global average pooling. Module
names follow timm's ``resnetv2`` (``stem.conv``, ``stages.S.blocks.B.norm1/conv1/...``,
``norm``) so timm checkpoints load by name (see ``planet_nn.models.weights``).

Depths 18 and 34 use basic blocks (two 3x3 convs), 50 uses bottlenecks (1x1, 3x3, 1x1,
expansion 4). ``width`` scales every channel count; ``in_channels`` sets the stem's input.
Works with ``torch.channels_last`` inputs and weights (no ``view`` on strided tensors).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

STAGE_BLOCKS = {18: (2, 2, 2, 2), 34: (3, 4, 6, 3), 50: (3, 4, 6, 3)}
STAGE_STRIDES = (1, 2, 2, 2)


def _channels(base: int, width: float) -> int:
    """Scaled channel count, at least 4."""
    return max(4, int(round(base * width)))


class PreActBasic(nn.Module):
    """norm1 -> relu -> conv1 (3x3, stride) -> norm2 -> relu -> conv2 (3x3), plus shortcut."""

    expansion = 1

    def __init__(self, in_chs: int, mid_chs: int, stride: int) -> None:
        super().__init__()
        out_chs = mid_chs * self.expansion
        self.norm1 = nn.BatchNorm2d(in_chs)
        self.conv1 = nn.Conv2d(in_chs, mid_chs, 3, stride, 1, bias=False)
        self.norm2 = nn.BatchNorm2d(mid_chs)
        self.conv2 = nn.Conv2d(mid_chs, out_chs, 3, 1, 1, bias=False)
        self.downsample = _Downsample(in_chs, out_chs, stride) if (stride != 1 or in_chs != out_chs) else None
        self.act = nn.ReLU(inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # (B, Cin, H, W) -> (B, Cout, H/s, W/s)
        x_pre = self.act(self.norm1(x))
        shortcut = x if self.downsample is None else self.downsample(x_pre)
        x = self.conv1(x_pre)
        x = self.conv2(self.act(self.norm2(x)))
        return x + shortcut


class PreActBottleneck(nn.Module):
    """norm1 -> conv1 (1x1) -> norm2 -> conv2 (3x3, stride) -> norm3 -> conv3 (1x1, x4)."""

    expansion = 4

    def __init__(self, in_chs: int, mid_chs: int, stride: int) -> None:
        super().__init__()
        out_chs = mid_chs * self.expansion
        self.norm1 = nn.BatchNorm2d(in_chs)
        self.conv1 = nn.Conv2d(in_chs, mid_chs, 1, bias=False)
        self.norm2 = nn.BatchNorm2d(mid_chs)
        self.conv2 = nn.Conv2d(mid_chs, mid_chs, 3, stride, 1, bias=False)
        self.norm3 = nn.BatchNorm2d(mid_chs)
        self.conv3 = nn.Conv2d(mid_chs, out_chs, 1, bias=False)
        self.downsample = _Downsample(in_chs, out_chs, stride) if (stride != 1 or in_chs != out_chs) else None
        self.act = nn.ReLU(inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # (B, Cin, H, W) -> (B, Cout, H/s, W/s)
        x_pre = self.act(self.norm1(x))
        shortcut = x if self.downsample is None else self.downsample(x_pre)
        x = self.conv1(x_pre)
        x = self.conv2(self.act(self.norm2(x)))
        x = self.conv3(self.act(self.norm3(x)))
        return x + shortcut


class _Downsample(nn.Module):
    """1x1 projection shortcut applied to the pre-activated input (timm: ``downsample.conv``)."""

    def __init__(self, in_chs: int, out_chs: int, stride: int) -> None:
        super().__init__()
        self.conv = nn.Conv2d(in_chs, out_chs, 1, stride, bias=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.conv(x)


class _Stage(nn.Module):
    def __init__(self, block: type[nn.Module], in_chs: int, mid_chs: int, n_blocks: int, stride: int) -> None:
        super().__init__()
        blocks = []
        for k in range(n_blocks):
            blocks.append(block(in_chs, mid_chs, stride if k == 0 else 1))
            in_chs = mid_chs * block.expansion
        self.blocks = nn.Sequential(*blocks)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.blocks(x)


class _Stem(nn.Module):
    """7x7 stride-2 conv then 3x3 stride-2 max-pool: (B, C, H, W) -> (B, 64w, H/4, W/4)."""

    def __init__(self, in_chs: int, out_chs: int) -> None:
        super().__init__()
        self.conv = nn.Conv2d(in_chs, out_chs, 7, 2, 3, bias=False)
        self.pool = nn.MaxPool2d(3, 2, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.pool(self.conv(x))


def grid_pool(fmap: torch.Tensor, grid: int) -> torch.Tensor:
    """(B, D, h, w) -> (B, D, grid, grid): ``F.adaptive_avg_pool2d(fmap, grid)``, exportable.

    Where ``grid`` divides the map it is that call. Where it does not (a 96 px input leaves a
    3 x 3 map for a 2 x 2 grid) the ONNX exporter refuses adaptive pooling, so the same bins
    are averaged slice by slice: bin i spans [floor(i n / g), ceil((i + 1) n / g)), the bins
    PyTorch's adaptive pooling uses (neighbouring bins overlap), from the map's static size.
    """
    h, w = int(fmap.shape[-2]), int(fmap.shape[-1])
    if h % grid == 0 and w % grid == 0:
        return F.adaptive_avg_pool2d(fmap, grid)

    def bins(n: int) -> list[tuple[int, int]]:
        return [((i * n) // grid, -((-(i + 1) * n) // grid)) for i in range(grid)]

    rows = [
        torch.stack([fmap[:, :, r0:r1, c0:c1].mean(dim=(2, 3)) for c0, c1 in bins(w)], dim=-1)
        for r0, r1 in bins(h)
    ]
    return torch.stack(rows, dim=-2)


class ResNetV2(nn.Module):
    """Pre-activation ResNet feature extractor; ``forward_features`` gives the pooled vector."""

    def __init__(self, depth: int = 50, width: float = 1.0, in_channels: int = 3, pool_grid: int = 1) -> None:
        super().__init__()
        if depth not in STAGE_BLOCKS:
            raise ValueError(f"depth must be one of {sorted(STAGE_BLOCKS)}, got {depth}")
        block = PreActBottleneck if depth >= 50 else PreActBasic
        self.depth, self.width, self.in_channels = depth, width, in_channels
        stem_chs = _channels(64, width)
        self.stem = _Stem(in_channels, stem_chs)
        stages, in_chs = [], stem_chs
        for s, (n, stride) in enumerate(zip(STAGE_BLOCKS[depth], STAGE_STRIDES, strict=True)):
            mid = _channels(64 * 2**s, width)
            stages.append(_Stage(block, in_chs, mid, n, stride))
            in_chs = mid * block.expansion
        self.stages = nn.Sequential(*stages)
        self.norm = nn.BatchNorm2d(in_chs)
        self.act = nn.ReLU(inplace=True)
        self.pool_grid = pool_grid  # 1: global average pool; g: g x g average-pooled layout, flattened
        self.num_features = in_chs * pool_grid**2  # D of forward_features
        self._init_weights()

    def _init_weights(self) -> None:
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
            elif isinstance(m, nn.BatchNorm2d):
                nn.init.ones_(m.weight)
                nn.init.zeros_(m.bias)

    def forward_map(self, x: torch.Tensor) -> torch.Tensor:
        """(B, C, H, W) -> (B, D, H/32, W/32) final activated feature map."""
        return self.act(self.norm(self.stages(self.stem(x))))

    def forward_features(self, x: torch.Tensor) -> torch.Tensor:
        """(B, C, H, W) -> (B, D) average-pooled features.

        ``pool_grid`` 1 pools globally (D = channels, the thesis's extractor); g > 1 pools to a
        g x g grid and flattens it (D = channels * g^2), so the vector keeps *where* on the
        image each feature is: two views of one place are compared part by part.
        """
        fmap = self.forward_map(x)
        if self.pool_grid == 1:
            return fmap.mean(dim=(2, 3))
        return grid_pool(fmap, self.pool_grid).flatten(1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.forward_features(x)
