"""EMAC's actor as a numpy forward pass, so that planning with a shipped policy needs no
torch (whose import alone takes seconds).

`export_actor` turns a checkpoint's actor state dict into plain arrays (`policy.npz`,
written by `uavcover train` beside `policy.pt`); `NumpyEmacActor` computes the same
embeddings and logits as `networks.EmacActor` from them (tests/learn compare the two).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from uavcover.errors import ConfigError

#: Must match networks._DIRECT_SCALE (checked by the tests).
DIRECT_SCALE = 8.0
NPZ_FORMAT = "uavcover.policy-npz.v1"


def export_actor(state: dict[str, Any], header: dict[str, Any], path: Path) -> Path:
    """Write an actor state dict (tensors) and the checkpoint's header (algo, config,
    task, meta: plain data) as one .npz; written to a temporary name, then renamed."""
    arrays = {f"w/{k}": v.detach().cpu().numpy() for k, v in state.items()}
    arrays["header"] = np.frombuffer(
        json.dumps({"format": NPZ_FORMAT, **header}).encode(), dtype=np.uint8
    )
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, **arrays)
    tmp.replace(path)
    return path


def load_npz(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(header, weights) of a policy .npz; a clear error for anything else."""
    try:
        with np.load(path, allow_pickle=False) as data:
            header = json.loads(bytes(data["header"]).decode())
            weights = {k[2:]: data[k] for k in data.files if k.startswith("w/")}
    except Exception as err:  # zip, key and JSON errors alike mean "not ours"
        raise ConfigError(
            "policy", f"{path} is not a readable uavcover policy ({type(err).__name__})"
        ) from err
    if header.get("format") != NPZ_FORMAT:
        raise ConfigError("policy", f"{path} is not a uavcover policy export")
    return header, weights


def _linear(w: dict[str, np.ndarray], name: str, x: np.ndarray) -> np.ndarray:
    out = x @ w[f"{name}.weight"].T
    bias = w.get(f"{name}.bias")
    return out + bias if bias is not None else out


def _mlp(w: dict[str, np.ndarray], prefix: str, x: np.ndarray) -> np.ndarray:
    """A `networks.mlp` (Linear, Tanh, ..., Linear) from its state dict entries."""
    layers = sorted(
        {int(k.split(".")[1]) for k in w if k.startswith(prefix + ".") and k.endswith("weight")}
    )
    for j, idx in enumerate(layers):
        x = _linear(w, f"{prefix}.{idx}", x)
        if j < len(layers) - 1:
            x = np.tanh(x)
    return x


class NumpyEmacActor:
    """The embeddings and logits of `networks.EmacActor`, from exported weights.

    far_fields: {k: (start, end)} as for EmacActor; action_features: F (0: the paper's head).
    """

    def __init__(
        self,
        weights: dict[str, np.ndarray],
        embed_dim: int,
        far_fields: dict[int, tuple[int, int]] | None,
        action_features: int,
    ) -> None:
        self.w = {k: v.astype(np.float32) for k, v in weights.items()}
        self.embed_dim = embed_dim
        self.far_fields = dict(far_fields or {})
        self.action_features = action_features

    def embed_one(self, k: int, x: np.ndarray) -> np.ndarray:
        """(..., d) embeddings of type-k observations x (..., obs_dim(k))."""
        if k in self.far_fields:
            lo, hi = self.far_fields[k]
            x = np.concatenate([x, (x[..., lo:hi] < 1.0 - 1e-4).astype(np.float32)], axis=-1)
        return np.maximum(_linear(self.w, f"embed.{k}.0", x), 0.0)

    def logits(self, emb: np.ndarray, features: np.ndarray | None = None) -> np.ndarray:
        """(..., 9) logits from embeddings (..., d) and action features (..., 9, F)."""
        if not self.action_features:
            return _mlp(self.w, "actor", emb)
        if features is None:
            raise ValueError("this actor scores actions from their features; pass them")
        h = np.tanh(
            _linear(self.w, "from_embed", emb)[..., None, :]
            + _linear(self.w, "from_features", features)
        )
        out = _mlp(self.w, "actor", h) + DIRECT_SCALE * _linear(self.w, "direct", features)
        return out[..., 0]
