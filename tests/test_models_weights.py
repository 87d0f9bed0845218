"""Backbone weights from local files: timm and torchvision ResNet-50 layouts, mismatches."""

from __future__ import annotations

import pytest
import torch
from safetensors.torch import save_file

from planet_nn.errors import ConfigError, DataError
from planet_nn.models.config import preset
from planet_nn.models.registry import build_model
from planet_nn.models.resnet_v2 import ResNetV2
from planet_nn.models.weights import load_backbone_weights, read_state_dict


def torchvision_resnet50_state_dict(seed: int = 0) -> dict[str, torch.Tensor]:
    """A state dict with torchvision's ResNet-50 key layout and shapes (random values)."""
    g = torch.Generator().manual_seed(seed)
    sd: dict[str, torch.Tensor] = {}

    def conv(*shape: int) -> torch.Tensor:  # He-scaled so a forward stays finite
        fan_in = shape[1] * shape[2] * shape[3]
        return torch.randn(*shape, generator=g) * (2.0 / fan_in) ** 0.5

    def bn(prefix: str, c: int) -> None:
        sd[f"{prefix}.weight"] = torch.rand(c, generator=g) + 0.5
        sd[f"{prefix}.bias"] = torch.randn(c, generator=g)
        sd[f"{prefix}.running_mean"] = torch.randn(c, generator=g)
        sd[f"{prefix}.running_var"] = torch.rand(c, generator=g) + 0.5
        sd[f"{prefix}.num_batches_tracked"] = torch.tensor(7)

    sd["conv1.weight"] = conv(64, 3, 7, 7)
    bn("bn1", 64)
    in_c = 64
    for layer, (n, mid) in enumerate(zip((3, 4, 6, 3), (64, 128, 256, 512), strict=True), start=1):
        for b in range(n):
            p = f"layer{layer}.{b}"
            sd[f"{p}.conv1.weight"] = conv(mid, in_c, 1, 1)
            bn(f"{p}.bn1", mid)
            sd[f"{p}.conv2.weight"] = conv(mid, mid, 3, 3)
            bn(f"{p}.bn2", mid)
            sd[f"{p}.conv3.weight"] = conv(mid * 4, mid, 1, 1)
            bn(f"{p}.bn3", mid * 4)
            if b == 0:
                sd[f"{p}.downsample.0.weight"] = conv(mid * 4, in_c, 1, 1)
                bn(f"{p}.downsample.1", mid * 4)
            in_c = mid * 4
    sd["fc.weight"] = torch.randn(1000, 2048, generator=g)
    sd["fc.bias"] = torch.randn(1000, generator=g)
    return sd


@pytest.fixture(scope="module")
def torchvision_sd():
    return torchvision_resnet50_state_dict()


@pytest.fixture(scope="module")
def torchvision_file(tmp_path_factory, torchvision_sd):
    path = tmp_path_factory.mktemp("w") / "resnet50_torchvision.pth"
    torch.save({"state_dict": torchvision_sd}, path)
    return path


def test_torchvision_layout_maps_by_name_and_reports_unused(torchvision_file, torchvision_sd):
    sd = torchvision_sd
    backbone = ResNetV2(50, 1.0, 3)
    report = load_backbone_weights(backbone, torchvision_file)
    own = backbone.state_dict()
    assert report.layout == "torchvision"
    assert report.missing == []
    assert sorted(report.unused) == sorted(k for k in sd if ".downsample.1." in k or k.startswith("fc."))
    torch.testing.assert_close(own["stem.conv.weight"], sd["conv1.weight"])
    torch.testing.assert_close(own["stages.2.blocks.4.conv2.weight"], sd["layer3.4.conv2.weight"])
    torch.testing.assert_close(
        own["stages.1.blocks.0.downsample.conv.weight"], sd["layer2.0.downsample.0.weight"]
    )
    # v1 BN after conv N feeds our pre-activation norm N+1; a block's last BN the next norm1
    torch.testing.assert_close(own["stages.0.blocks.0.norm1.running_mean"], sd["bn1.running_mean"])
    torch.testing.assert_close(own["stages.0.blocks.0.norm2.weight"], sd["layer1.0.bn1.weight"])
    torch.testing.assert_close(own["stages.1.blocks.0.norm1.bias"], sd["layer1.2.bn3.bias"])
    torch.testing.assert_close(own["norm.running_var"], sd["layer4.2.bn3.running_var"])
    out = backbone.eval().forward_features(torch.rand(1, 3, 64, 64))
    assert out.shape == (1, 2048) and torch.isfinite(out).all()


def test_timm_layout_safetensors_with_prefix_loads_one_to_one(tmp_path):
    src = ResNetV2(50, 1.0, 3)
    with torch.no_grad():
        for p in src.parameters():
            p.add_(0.01)
    sd = {f"module.{k}": v.clone() for k, v in src.state_dict().items()}
    sd["module.head.fc.weight"] = torch.zeros(1000, 2048)
    path = tmp_path / "resnetv2_50.safetensors"
    save_file(sd, str(path))
    dst = ResNetV2(50, 1.0, 3)
    report = load_backbone_weights(dst, path)
    assert report.layout == "timm" and report.missing == [] and report.unused == ["head.fc.weight"]
    for k, v in src.state_dict().items():
        torch.testing.assert_close(dst.state_dict()[k], v)


def test_shape_mismatch_names_the_first_key(torchvision_file):
    with pytest.raises(DataError, match=r"key 'conv1\.weight' \(-> 'stem\.conv\.weight'\) has shape"):
        load_backbone_weights(ResNetV2(50, 0.5, 3), torchvision_file)
    with pytest.raises(DataError, match=r"'conv1\.weight'.*\(64, 3, 7, 7\).*\(64, 1, 7, 7\)"):
        load_backbone_weights(ResNetV2(50, 1.0, 1), torchvision_file)


def test_foreign_or_missing_files_are_data_errors(tmp_path):
    with pytest.raises(DataError, match="does not exist"):
        read_state_dict(tmp_path / "nope.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint")
    with pytest.raises(DataError, match="cannot read weights"):
        read_state_dict(junk)
    other = tmp_path / "other.pt"
    torch.save({"encoder.weight": torch.zeros(3)}, other)
    with pytest.raises(DataError, match="do not look like a ResNet"):
        load_backbone_weights(ResNetV2(18, 0.25, 3), other)


def test_build_model_loads_pretrained_into_both_towers(torchvision_file, torchvision_sd):
    cfg = preset("v0_tiny", depth=50, width=1.0, grey_to_rgb=True, pretrained=str(torchvision_file))
    model = build_model(cfg)
    w = torchvision_sd["conv1.weight"]
    torch.testing.assert_close(model.query_tower.backbone.stem.conv.weight, w)
    torch.testing.assert_close(model.map_tower.backbone.stem.conv.weight, w)
    assert model.pretrained_report.missing == []


def test_pretrained_needs_three_backbone_channels():
    with pytest.raises(ConfigError, match="grey_to_rgb"):
        preset("v0_tiny", pretrained="x.pt")
