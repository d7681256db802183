"""Q-networks. Observations arrive channels-last (B, H, W, C) as stored by the buffers.

- ``NatureCNN``: Mnih et al. (2015), 32 8x8/4, 64 4x4/2, 64 3x3/1, fc 512; used for the
  40x40x3 MiniGrid images (the TER code's network).
- ``MinAtarCNN``: Young & Tian (2019), conv 16 3x3/1, fc 128; for MinAtar's 10x10xC grids.
- ``MLP``: two hidden layers over the flattened observation; small enough for CPU runs on the
  compact symbolic MiniGrid grid.

Every network scales its input by ``input_scale`` (1/255 for RGB) inside ``forward`` so the
buffer can keep compact uint8 / bool observations.
"""

from __future__ import annotations

import math

import torch
from torch import nn


class _ScaledInput(nn.Module):
    def __init__(self, input_scale: float) -> None:
        super().__init__()
        self.input_scale = float(input_scale)

    def _prepare(self, obs: torch.Tensor) -> torch.Tensor:
        return obs.to(torch.float32) * self.input_scale


class _ConvQNetwork(_ScaledInput):
    def __init__(self, obs_shape: tuple[int, ...], n_actions: int, convs: nn.Sequential, hidden: int,
                 input_scale: float) -> None:
        super().__init__(input_scale)
        if len(obs_shape) != 3:
            raise ValueError(f"obs_shape: expected (height, width, channels), got {obs_shape}")
        self.convs = convs
        with torch.no_grad():
            height, width, channels = obs_shape
            flat = self.convs(torch.zeros(1, channels, height, width)).flatten(1).shape[1]
        self.head = nn.Sequential(nn.Linear(flat, hidden), nn.ReLU(), nn.Linear(hidden, n_actions))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = self._prepare(obs).permute(0, 3, 1, 2)  # (B, H, W, C) -> (B, C, H, W)
        return self.head(self.convs(x).flatten(1))


class NatureCNN(_ConvQNetwork):
    def __init__(self, obs_shape: tuple[int, ...], n_actions: int, input_scale: float = 1 / 255) -> None:
        channels = obs_shape[-1]
        convs = nn.Sequential(
            nn.Conv2d(channels, 32, 8, stride=4), nn.ReLU(),
            nn.Conv2d(32, 64, 4, stride=2), nn.ReLU(),
            nn.Conv2d(64, 64, 3, stride=1), nn.ReLU(),
        )
        super().__init__(obs_shape, n_actions, convs, 512, input_scale)


class MinAtarCNN(_ConvQNetwork):
    def __init__(self, obs_shape: tuple[int, ...], n_actions: int, input_scale: float = 1.0) -> None:
        convs = nn.Sequential(nn.Conv2d(obs_shape[-1], 16, 3, stride=1), nn.ReLU())
        super().__init__(obs_shape, n_actions, convs, 128, input_scale)


class MLP(_ScaledInput):
    def __init__(self, obs_shape: tuple[int, ...], n_actions: int, input_scale: float = 1.0,
                 hidden_size: int = 256) -> None:
        super().__init__(input_scale)
        features = math.prod(obs_shape)
        self.layers = nn.Sequential(
            nn.Linear(features, hidden_size), nn.ReLU(),
            nn.Linear(hidden_size, hidden_size), nn.ReLU(),
            nn.Linear(hidden_size, n_actions),
        )

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.layers(self._prepare(obs).flatten(1))


def choose_network(obs_shape: tuple[int, ...]) -> str:
    """``auto``: Nature CNN for images at least 36 pixels wide (it needs 36x36), MinAtar CNN for
    other 3-D grids, MLP for everything else."""
    if len(obs_shape) == 3 and min(obs_shape[0], obs_shape[1]) >= 36:
        return "nature"
    if len(obs_shape) == 3 and min(obs_shape[0], obs_shape[1]) >= 3 and obs_shape[2] <= 16:
        return "minatar"
    return "mlp"


def make_network(kind: str, obs_shape: tuple[int, ...], n_actions: int, *, input_scale: float,
                 hidden_size: int = 256) -> nn.Module:
    """Builds the Q-network ``kind`` (``auto``, ``nature``, ``minatar`` or ``mlp``)."""
    if kind == "auto":
        kind = choose_network(obs_shape)
    if kind == "nature":
        return NatureCNN(obs_shape, n_actions, input_scale)
    if kind == "minatar":
        return MinAtarCNN(obs_shape, n_actions, input_scale)
    if kind == "mlp":
        return MLP(obs_shape, n_actions, input_scale, hidden_size)
    raise ValueError(f"network: expected one of auto, nature, minatar, mlp, got {kind!r}")
