"""A model folder: ``model.pt`` (checkpoint), ``model.ts`` (TorchScript), ``config.json``.

The checkpoint holds the weights, network and training config, normalisers (buffers of the
weights), feature names and units, the split's trial keys, metrics, provenance, and the
training split's features and targets (so baselines can be refitted on the same split).
"""

from __future__ import annotations

import io
import json
import warnings
from pathlib import Path
from typing import Any, Dict, Tuple

import torch

from model.errors import ModelError
from model.network import DockingDistanceNet, ExportNet

FORMAT = 1
CHECKPOINT, TORCHSCRIPT, CONFIG = "model.pt", "model.ts", "config.json"


def save(out: Path, net: DockingDistanceNet, meta: Dict[str, Any]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    payload = {"format": FORMAT, "state_dict": net.state_dict(), **meta}
    # serialised in memory and written by Python: a failed write (a full disk) is an OSError
    # naming the file, not torch's "iostream error"
    buffer = io.BytesIO()
    torch.save(payload, buffer)
    (out / CHECKPOINT).write_bytes(buffer.getvalue())
    with warnings.catch_warnings():  # TorchScript is deprecated in torch 2.13 but still the
        warnings.simplefilter("ignore", DeprecationWarning)  # one format robots load without
        scripted = torch.jit.script(ExportNet(net).eval())  # project code (see README)
        frozen = torch.jit.optimize_for_inference(
            torch.jit.freeze(scripted, preserved_attrs=["feature_names", "wall_names"])
        )
        buffer = io.BytesIO()
        torch.jit.save(frozen, buffer)
    (out / TORCHSCRIPT).write_bytes(buffer.getvalue())
    readable = {k: v for k, v in meta.items() if k not in ("train_data",)}
    (out / CONFIG).write_text(json.dumps(readable, indent=2, default=str) + "\n")


def load(folder: Path) -> Tuple[DockingDistanceNet, Dict[str, Any]]:
    path = Path(folder) / CHECKPOINT
    if not path.is_file():
        raise ModelError(f"{folder}: no model checkpoint ({CHECKPOINT}) there")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:
        raise ModelError(f"{path}: not a readable checkpoint ({err})") from err
    if payload.get("format") != FORMAT:
        raise ModelError(f"{path}: checkpoint format {payload.get('format')!r}, expected {FORMAT}")
    shape = payload["train_config"]["network"]
    net = DockingDistanceNet(
        payload["features"],
        payload["walls"],
        shape["hidden"],
        shape["quantiles"],
        shape.get("activation", "relu"),  # checkpoints before the choice: ReLU
    )
    net.load_state_dict(payload["state_dict"])
    net.eval()
    return net, payload
