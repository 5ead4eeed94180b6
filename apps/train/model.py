"""1D ResNet-18 for learned inertial displacement (docs/learning.md).

Layout follows TLIO's ResNet1D (Liu et al. 2020), itself ResNet-18 (He et al. 2016) in 1D:

    input  [N, 6, 400]   gravity-aligned (heading frame) gyro and specific force
    stem   Conv1d(6, w, k=7, s=2, p=3) + BatchNorm1d + ReLU + MaxPool1d(k=3, s=2, p=1)
    layer1 2 x BasicBlock1D(w)            stride 1      (400 -> 200 -> 100 -> 100)
    layer2 2 x BasicBlock1D(2w)           stride 2      (-> 50)
    layer3 2 x BasicBlock1D(4w)           stride 2      (-> 25)
    layer4 2 x BasicBlock1D(8w)           stride 2      (-> 13)
    global average pool over time -> [N, 8w]
    heads  Linear(8w, 3) -> displacement [m];  Linear(8w, 3) -> log_sigma [log m]
           with modes K > 1: Linear(8w, 3K) displacement, Linear(8w, 3K) log_sigma and
           Linear(8w, K) mode_logit, a K-component mixture (docs/learning.md §3 "Modes")

BasicBlock1D: conv3-BN-ReLU-conv3-BN, identity (or 1x1 conv + BN when the shape changes)
added, ReLU. `width` w = 64 gives the full ResNet-18 channels 64/128/256/512; smaller widths
give the same layout with proportionally narrower layers (parameters scale with w²).

TLIO's heads are fully connected blocks over the flattened last feature map; here the heads sit
on a global average pool (as the original ResNet), which keeps the network independent of the
window length except through the receptive field, and makes it small enough for CPU training.
"""

import torch
from torch import nn

INPUT_CHANNELS = 6
BLOCKS = (2, 2, 2, 2)


class BasicBlock1D(nn.Module):
    def __init__(self, in_channels, out_channels, stride):
        super().__init__()
        self.conv1 = nn.Conv1d(in_channels, out_channels, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm1d(out_channels)
        self.conv2 = nn.Conv1d(out_channels, out_channels, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm1d(out_channels)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = None
        if stride != 1 or in_channels != out_channels:
            self.downsample = nn.Sequential(
                nn.Conv1d(in_channels, out_channels, 1, stride, bias=False),
                nn.BatchNorm1d(out_channels))

    def forward(self, x):
        identity = x if self.downsample is None else self.downsample(x)
        y = self.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        return self.relu(y + identity)


class ResNet1D(nn.Module):
    """ResNet-18 in 1D with a displacement head and a log-sigma head (and, with modes > 1, a
    mode-logit head: forward then returns (displacement [N, 3K], log_sigma [N, 3K],
    mode_logit [N, K]), mode k in columns 3k..3k+2)."""

    def __init__(self, width=64, blocks=BLOCKS, in_channels=INPUT_CHANNELS, modes=1):
        super().__init__()
        if width < 1:
            raise ValueError("width must be >= 1")
        if modes < 1:
            raise ValueError("modes must be >= 1")
        self.width = width
        self.modes = modes
        self.blocks = tuple(blocks)
        self.stem = nn.Sequential(
            nn.Conv1d(in_channels, width, 7, 2, 3, bias=False),
            nn.BatchNorm1d(width),
            nn.ReLU(inplace=True),
            nn.MaxPool1d(3, 2, 1))
        layers = []
        channels = width
        for stage, count in enumerate(self.blocks):
            out = width * (2 ** stage)
            for b in range(count):
                stride = 2 if (stage > 0 and b == 0) else 1
                layers.append(BasicBlock1D(channels, out, stride))
                channels = out
        self.layers = nn.Sequential(*layers)
        self.pool = nn.AdaptiveAvgPool1d(1)
        self.displacement_head = nn.Linear(channels, 3 * modes)
        self.log_sigma_head = nn.Linear(channels, 3 * modes)
        self.mode_head = nn.Linear(channels, modes) if modes > 1 else None
        self._init_weights()

    def _init_weights(self):
        for m in self.modules():
            if isinstance(m, nn.Conv1d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
            elif isinstance(m, nn.BatchNorm1d):
                nn.init.ones_(m.weight)
                nn.init.zeros_(m.bias)
        # Zero-init the last BN of each residual branch (He et al. "bag of tricks"): each block
        # starts as identity, which stabilises training of narrow networks.
        for m in self.modules():
            if isinstance(m, BasicBlock1D):
                nn.init.zeros_(m.bn2.weight)
        # Start the uncertainty head at sigma ~ 0.1-0.4 m, not at an arbitrary value.
        nn.init.normal_(self.log_sigma_head.weight, std=1e-3)
        nn.init.constant_(self.log_sigma_head.bias, -1.5)
        if self.mode_head is not None:
            # Equal mode weights at the start; the modes' means start apart (random head
            # weights), and the winner-takes-all MSE phase separates them.
            nn.init.normal_(self.mode_head.weight, std=1e-3)
            nn.init.zeros_(self.mode_head.bias)

    def forward(self, imu):
        x = self.layers(self.stem(imu))
        x = torch.flatten(self.pool(x), 1)
        if self.mode_head is None:
            return self.displacement_head(x), self.log_sigma_head(x)
        return self.displacement_head(x), self.log_sigma_head(x), self.mode_head(x)


def count_parameters(model):
    """Number of trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


if __name__ == "__main__":
    for w in (8, 16, 24, 32, 64):
        print(f"width {w:3d}: {count_parameters(ResNet1D(w)):>10,d} parameters")
