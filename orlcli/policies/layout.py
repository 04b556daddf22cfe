"""The 4-5-1 tanh network's shape and parameter layout, and its policy files, without torch.

The training path (the compiled kernel in ``orlcli.envs.cartpole`` and CMA-ES) only
needs parameter counts and the vector order, and a policy file's schema needs no
network either; keeping them here spares every worker process the ~1 s import of
torch. ``orlcli.policies.mlp`` (the torch module) re-exports all of it. A policy file
is read by ``orlcli.inputs.read_policy_file``; this module parses what it holds.

Parameter vector order (one order, used everywhere: CMA-ES search space, the batched
kernel, the policy files)::

    with bias:    [W1 (5x4, row-major) | b1 (5) | W2 (1x5) | b2 (1)]   31 numbers
    without bias: [W1 (5x4, row-major) | W2 (1x5)]                     25 numbers

This is the order of the torch module's ``parameters()``, where row ``j`` of W1
holds the input weights of hidden unit ``j``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from orlcli.seeding import MAX_SEED

INPUTS = 4
HIDDEN = 5
OUTPUTS = 1
#: Largest policy file ``orlcli.inputs.read_policy_file`` reads; a real one is about 2 kB.
MAX_POLICY_BYTES = 1_000_000


def n_params(bias: bool) -> int:
    """31 with biases, 25 without."""
    return HIDDEN * INPUTS + OUTPUTS * HIDDEN + ((HIDDEN + OUTPUTS) if bias else 0)


@dataclass(frozen=True)
class Weights:
    """The network's weights as arrays; ``hidden_bias``/``output_bias`` are None without biases."""

    hidden_weight: np.ndarray  # (5, 4)
    hidden_bias: np.ndarray | None  # (5,)
    output_weight: np.ndarray  # (1, 5)
    output_bias: np.ndarray | None  # (1,)

    @property
    def bias(self) -> bool:
        return self.hidden_bias is not None


def unflatten(vector: np.ndarray, bias: bool) -> Weights:
    """Split a parameter vector in the documented order into weight arrays (copies)."""
    v = np.asarray(vector, dtype=np.float64).ravel()
    if v.size != n_params(bias):
        raise ValueError(f"expected {n_params(bias)} parameters, got {v.size}")
    i = 0
    w1 = v[i : i + HIDDEN * INPUTS].reshape(HIDDEN, INPUTS).copy()
    i += HIDDEN * INPUTS
    b1 = None
    if bias:
        b1 = v[i : i + HIDDEN].copy()
        i += HIDDEN
    w2 = v[i : i + OUTPUTS * HIDDEN].reshape(OUTPUTS, HIDDEN).copy()
    i += OUTPUTS * HIDDEN
    b2 = v[i : i + OUTPUTS].copy() if bias else None
    return Weights(w1, b1, w2, b2)


def flatten(weights: Weights) -> np.ndarray:
    """The inverse of ``unflatten``."""
    parts = [np.asarray(weights.hidden_weight, dtype=np.float64).ravel()]
    if weights.bias:
        parts.append(np.asarray(weights.hidden_bias, dtype=np.float64).ravel())
    parts.append(np.asarray(weights.output_weight, dtype=np.float64).ravel())
    if weights.bias:
        parts.append(np.asarray(weights.output_bias, dtype=np.float64).ravel())
    return np.concatenate(parts)


def policy_document(vector: np.ndarray, bias: bool, solved_on_reset_seed: int | None) -> dict:
    """The policy file's JSON object (docs/neuroevo.md, "Outputs"), weights listed explicitly."""
    w = unflatten(vector, bias)
    return {
        "architecture": {"inputs": INPUTS, "hidden": HIDDEN, "activation": "tanh", "bias": bias},
        "hidden_weight": w.hidden_weight.tolist(),
        "hidden_bias": None if w.hidden_bias is None else w.hidden_bias.tolist(),
        "output_weight": w.output_weight.tolist(),
        "output_bias": None if w.output_bias is None else w.output_bias.tolist(),
        "solved_on_reset_seed": solved_on_reset_seed,
    }


def _numbers(value: Any, shape: tuple[int, ...], key: str) -> np.ndarray:
    described = "x".join(map(str, shape))
    error = ValueError(f'"{key}" must be a {described} list of finite numbers')
    if not isinstance(value, list):
        raise error
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError, RecursionError):
        # OverflowError: an integer too large for a float (say 400 digits)
        raise error from None
    flat = np.ravel(np.asarray(value, dtype=object))
    if any(isinstance(x, bool) for x in flat):
        raise error
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise error
    return arr


def parse_policy_document(doc: Any) -> tuple[np.ndarray, bool, int | None]:
    """Validate a policy file's object; return (vector, bias, solved_on_reset_seed).

    Raises ``ValueError`` naming the first problem found.
    """
    if not isinstance(doc, dict):
        raise ValueError("the top level must be a JSON object")
    arch = doc.get("architecture")
    expected = {"inputs": INPUTS, "hidden": HIDDEN, "activation": "tanh"}
    if not isinstance(arch, dict) or any(arch.get(k) != v for k, v in expected.items()):
        raise ValueError('"architecture" must be {"inputs": 4, "hidden": 5, "activation": "tanh"}')
    bias = arch.get("bias")
    if not isinstance(bias, bool):
        raise ValueError('"architecture.bias" must be true or false')
    for key in ("hidden_weight", "hidden_bias", "output_weight", "output_bias"):
        if key not in doc:
            raise ValueError(f'missing "{key}"')
    w1 = _numbers(doc["hidden_weight"], (HIDDEN, INPUTS), "hidden_weight")
    w2 = _numbers(doc["output_weight"], (OUTPUTS, HIDDEN), "output_weight")
    b1 = b2 = None
    if bias:
        b1 = _numbers(doc["hidden_bias"], (HIDDEN,), "hidden_bias")
        b2 = _numbers(doc["output_bias"], (OUTPUTS,), "output_bias")
    elif doc["hidden_bias"] is not None or doc["output_bias"] is not None:
        raise ValueError('"hidden_bias" and "output_bias" must be null when bias is false')
    if "solved_on_reset_seed" not in doc:
        raise ValueError('missing "solved_on_reset_seed" (an integer or null)')
    seed = doc["solved_on_reset_seed"]
    if seed is not None and (
        isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED
    ):
        raise ValueError('"solved_on_reset_seed" must be an integer from 0 to 2^32-1 or null')
    return flatten(Weights(w1, b1, w2, b2)), bias, seed
