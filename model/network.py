"""The docking-distance network: one MLP head per wall type, each with its own input
normaliser and target scale (fitted on the training split), predicting three quantiles.

The module is TorchScript-able and self-contained: ``forward(x, wall)`` takes raw features
(n, F) in the units of ``feature_names`` and the wall index (n,) and returns (n, 3) docking
distances [mm]: the lower bound, the median and the upper bound of the predictive interval
(the interval is widened or narrowed by a margin calibrated on the validation split).
"""

from typing import Dict, List, Sequence, Type

import torch
from torch import nn

ACTIVATION: Dict[str, Type[nn.Module]] = {"relu": nn.ReLU, "silu": nn.SiLU}


class WallHead(nn.Module):
    x_mean: torch.Tensor
    x_std: torch.Tensor
    y_mean: torch.Tensor
    y_std: torch.Tensor
    margin: torch.Tensor

    def __init__(
        self, n_features: int, hidden: Sequence[int], n_quantiles: int, activation: str = "relu"
    ) -> None:
        super().__init__()
        layers: List[nn.Module] = []
        width = n_features
        for size in hidden:
            layers += [nn.Linear(width, size), ACTIVATION[activation]()]
            width = size
        layers.append(nn.Linear(width, n_quantiles))
        self.mlp = nn.Sequential(*layers)
        self.register_buffer("x_mean", torch.zeros(n_features))
        self.register_buffer("x_std", torch.ones(n_features))
        self.register_buffer("y_mean", torch.zeros(1))
        self.register_buffer("y_std", torch.ones(1))
        self.register_buffer("margin", torch.zeros(1))

    def fit_scaling(self, x: torch.Tensor, y: torch.Tensor) -> None:
        std = x.std(dim=0)
        self.x_mean.copy_(x.mean(dim=0))
        self.x_std.copy_(torch.where(std > 1e-6, std, torch.ones_like(std)))
        self.y_mean.copy_(y.mean().reshape(1))
        self.y_std.copy_(y.std().clamp_min(1e-6).reshape(1))

    def normalised(self, x: torch.Tensor) -> torch.Tensor:
        """Quantiles in target-scale units (what the loss sees)."""
        out: torch.Tensor = self.mlp((x - self.x_mean) / self.x_std)
        return out

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return interval(self.normalised(x) * self.y_std + self.y_mean, self.margin)


def interval(q: torch.Tensor, margin: torch.Tensor) -> torch.Tensor:
    """(n, 3) low / median / high from raw quantiles [mm]: sorted (so crossed quantiles
    cannot invert the interval), the margin moved out of both ends, never past the median."""
    q, _ = torch.sort(q, dim=1)
    median = q[:, 1:2]
    low = torch.minimum(q[:, 0:1] - margin, median)
    high = torch.maximum(q[:, 2:3] + margin, median)
    return torch.cat([low, median, high], 1)


class DockingDistanceNet(nn.Module):
    def __init__(
        self,
        feature_names: Sequence[str],
        wall_names: Sequence[str],
        hidden: Sequence[int] = (64, 64),
        quantiles: Sequence[float] = (0.05, 0.5, 0.95),
        activation: str = "relu",
    ) -> None:
        super().__init__()
        self.feature_names: List[str] = list(feature_names)
        self.wall_names: List[str] = list(wall_names)
        self.quantiles: List[float] = list(quantiles)
        self.heads = nn.ModuleList(
            [WallHead(len(feature_names), hidden, len(quantiles), activation) for _ in wall_names]
        )

    def forward(self, x: torch.Tensor, wall: torch.Tensor) -> torch.Tensor:
        out = torch.zeros(x.shape[0], 3, dtype=x.dtype)
        for i, head in enumerate(self.heads):
            out = torch.where((wall == i).unsqueeze(1), head(x), out)
        return out


def pinball(pred: torch.Tensor, target: torch.Tensor, quantiles: torch.Tensor) -> torch.Tensor:
    """Mean quantile (pinball) loss; at q = 0.5 it is half the absolute error."""
    diff = target.unsqueeze(1) - pred
    return torch.maximum(quantiles * diff, (quantiles - 1.0) * diff).mean()


class ExportHead(nn.Module):
    """A WallHead for inference: normalisation folded into the first and last layers."""

    margin: torch.Tensor

    def __init__(self, head: WallHead) -> None:
        super().__init__()
        linears = [m for m in head.mlp if isinstance(m, nn.Linear)]
        activation = type(head.mlp[1])  # the head's own (ReLU or SiLU)
        layers: List[nn.Module] = []
        with torch.no_grad():
            for k, linear in enumerate(linears):
                weight, bias = linear.weight.clone(), linear.bias.clone()
                if k == 0:
                    weight = weight / head.x_std
                    bias = bias - weight @ head.x_mean
                if k == len(linears) - 1:
                    weight = weight * head.y_std
                    bias = bias * head.y_std + head.y_mean
                else:
                    layers.append(_linear(weight, bias))
                    layers.append(activation())
                    continue
                layers.append(_linear(weight, bias))
        self.mlp = nn.Sequential(*layers)
        self.register_buffer("margin", head.margin.clone())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return interval(self.mlp(x), self.margin)


def _linear(weight: torch.Tensor, bias: torch.Tensor) -> nn.Linear:
    layer = nn.Linear(weight.shape[1], weight.shape[0])
    with torch.no_grad():
        layer.weight.copy_(weight)
        layer.bias.copy_(bias)
    return layer


class ExportNet(nn.Module):
    """What ``model.ts`` holds: ``forward(x, wall)`` like DockingDistanceNet, running only the
    heads of the wall types present in the batch (one head for a single prediction)."""

    def __init__(self, net: DockingDistanceNet) -> None:
        super().__init__()
        self.feature_names: List[str] = list(net.feature_names)
        self.wall_names: List[str] = list(net.wall_names)
        self.quantiles: List[float] = list(net.quantiles)
        self.heads = nn.ModuleList([ExportHead(h) for h in net.heads if isinstance(h, WallHead)])

    def forward(self, x: torch.Tensor, wall: torch.Tensor) -> torch.Tensor:
        if x.shape[0] == 1:
            index = int(wall[0])
            for i, head in enumerate(self.heads):
                if i == index:
                    single: torch.Tensor = head(x)
                    return single
        out = torch.zeros(x.shape[0], 3, dtype=x.dtype)
        for i, head in enumerate(self.heads):
            out = torch.where((wall == i).unsqueeze(1), head(x), out)
        return out
