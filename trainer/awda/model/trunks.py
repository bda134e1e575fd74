"""Image trunks: a small conv net for CPUs and ResNet-18 (cut before avgpool) for the paper."""

from __future__ import annotations

import torch
from torch import nn

from awda.model.config import ModelConfig


def _conv_bn_relu(cin: int, cout: int, stride: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True)
    )


class ConvTrunk(nn.Module):
    """Stride-2 conv blocks; the map shrinks by 2 per entry of `channels`."""

    def __init__(self, channels: list[int], extra: int) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        cin = 3
        self.fine_end, self.fine_channels = 0, 3  # one stage: the image is the fine map
        for idx, cout in enumerate(channels):
            layers.append(_conv_bn_relu(cin, cout, 2))
            # Extra stride-1 convs only in the last two stages, where they are cheap.
            if idx >= len(channels) - 2:
                layers += [_conv_bn_relu(cout, cout, 1) for _ in range(extra)]
            if idx == len(channels) - 2:
                self.fine_end, self.fine_channels = len(layers), cout
            cin = cout
        self.body = nn.Sequential(*layers)
        self.out_channels = cin
        self.stride = 2 ** len(channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """[B, 3, H, W] -> [B, C, H / stride, W / stride]."""
        return self.body(x)

    def pyramid(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(the map at stride / 2, the last map): fine features for point heads."""
        fine = self.body[: self.fine_end](x)
        return fine, self.body[self.fine_end :](fine)


class BasicBlock(nn.Module):
    """ResNet basic block: two 3x3 convs with an identity (or 1x1 projection) shortcut."""

    def __init__(self, cin: int, cout: int, stride: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(cout)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(cout)
        self.relu = nn.ReLU(inplace=True)
        self.downsample: nn.Module | None = None
        if stride != 1 or cin != cout:
            self.downsample = nn.Sequential(
                nn.Conv2d(cin, cout, 1, stride, bias=False), nn.BatchNorm2d(cout)
            )

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # noqa: D102
        short = x if self.downsample is None else self.downsample(x)
        y = self.relu(self.bn1(self.conv1(x)))
        return self.relu(self.bn2(self.conv2(y)) + short)


class ResNet18Trunk(nn.Module):
    """ResNet-18 up to layer4 (512 channels, stride 32: 7x7 at 224 px).

    Module names follow the common ResNet layout (conv1, bn1, layer1..4) so a user-supplied
    ResNet-18 state dict loads directly; its classifier keys are ignored.
    """

    def __init__(self) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(3, 64, 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(64)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, 2, 1)
        widths = [64, 128, 256, 512]
        cin = 64
        for idx, w in enumerate(widths):
            stride = 1 if idx == 0 else 2
            setattr(
                self,
                f"layer{idx + 1}",
                nn.Sequential(BasicBlock(cin, w, stride), BasicBlock(w, w, 1)),
            )
            cin = w
        self.out_channels = 512
        self.fine_channels = 256
        self.stride = 32

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # noqa: D102
        return self.pyramid(x)[1]

    def pyramid(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(layer3 at stride 16, layer4 at stride 32)."""
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        fine = self.layer3(self.layer2(self.layer1(x)))
        return fine, self.layer4(fine)

    def load_weights(self, path: str) -> None:
        """Load a ResNet-18 state dict (e.g. ImageNet weights the user has); fc is dropped."""
        state = torch.load(path, map_location="cpu", weights_only=True)
        state = state.get("state_dict", state)
        state = {k.removeprefix("module.").removeprefix("backbone."): v for k, v in state.items()}
        state = {k: v for k, v in state.items() if not k.startswith("fc.")}
        missing, unexpected = self.load_state_dict(state, strict=False)
        if missing or unexpected:
            raise ValueError(f"{path}: missing {missing[:5]}, unexpected {unexpected[:5]}")


def build_trunk(cfg: ModelConfig) -> ConvTrunk | ResNet18Trunk:
    """The trunk a config names."""
    if cfg.trunk == "conv":
        return ConvTrunk(cfg.trunk_channels, cfg.trunk_extra)
    if cfg.trunk == "resnet18":
        trunk = ResNet18Trunk()
        if cfg.trunk_weights:
            trunk.load_weights(cfg.trunk_weights)
        return trunk
    raise ValueError(f"unknown trunk {cfg.trunk!r} (conv, resnet18)")
