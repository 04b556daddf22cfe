"""The CartPole policy of assignment part 1.2: 4 inputs, 5 tanh hidden units, 1 linear output.

Two architectures, chosen by ``bias``: the hidden and the output neurons both have a
bias (31 parameters) or neither has one (25 parameters). The action is
``int(output > 0)``: 1 pushes the cart right, 0 pushes it left.

Parameter vector order (one order, used everywhere: CMA-ES search space, the batched
kernel, the policy files)::

    with bias:    [W1 (5x4, row-major) | b1 (5) | W2 (1x5) | b2 (1)]   31 numbers
    without bias: [W1 (5x4, row-major) | W2 (1x5)]                     25 numbers

This is the order of ``module.parameters()`` (torch's ``parameters_to_vector``), where
row ``j`` of W1 holds the input weights of hidden unit ``j``.

The module computes in float64 by default. Gymnasium's observations are float32 (its
state is float64); the network casts them up. Computing in float64 makes the
compiled batch kernel and this module agree to the last few bits, so the sign of the
output, hence the action, is the same in both except at outputs within ~1e-15 of 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

INPUTS = 4
HIDDEN = 5
OUTPUTS = 1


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


class MLPPolicy(nn.Module):
    """4-5-1 network: ``out = W2 tanh(W1 s + b1) + b2``; the action is ``int(out > 0)``.

    >>> policy = MLPPolicy(bias=False)
    >>> sum(p.numel() for p in policy.parameters())
    25
    """

    def __init__(self, bias: bool = True, dtype: torch.dtype = torch.float64) -> None:
        super().__init__()
        self.bias = bias
        self.hidden = nn.Linear(INPUTS, HIDDEN, bias=bias, dtype=dtype)
        self.output = nn.Linear(HIDDEN, OUTPUTS, bias=bias, dtype=dtype)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x.to(self.hidden.weight.dtype)
        return self.output(torch.tanh(self.hidden(x)))

    def act(self, observation: Any) -> int:
        """The action for one observation (a length-4 array): ``int(output > 0)``."""
        with torch.no_grad():
            out = self.forward(torch.as_tensor(np.asarray(observation)))
        return int(out.item() > 0)

    def set_vector(self, vector: np.ndarray) -> MLPPolicy:
        """Load a parameter vector in the documented order; returns self."""
        v = np.asarray(vector, dtype=np.float64).ravel()
        if v.size != n_params(self.bias):
            raise ValueError(f"expected {n_params(self.bias)} parameters, got {v.size}")
        dtype = self.hidden.weight.dtype
        torch.nn.utils.vector_to_parameters(torch.as_tensor(v, dtype=dtype), self.parameters())
        return self

    def get_vector(self) -> np.ndarray:
        """The parameters as a float64 vector in the documented order."""
        with torch.no_grad():
            vec = torch.nn.utils.parameters_to_vector(self.parameters())
        return vec.detach().to(torch.float64).numpy().copy()

    @classmethod
    def from_vector(cls, vector: np.ndarray, bias: bool) -> MLPPolicy:
        return cls(bias=bias).set_vector(vector)


def policy_document(vector: np.ndarray, bias: bool, solved_on_reset_seed: int | None) -> dict:
    """The policy file's JSON object (schema of issue 5), weights listed explicitly."""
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
    except (TypeError, ValueError):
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
    seed = doc.get("solved_on_reset_seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ValueError('"solved_on_reset_seed" must be a non-negative integer or null')
    return flatten(Weights(w1, b1, w2, b2)), bias, seed
