"""The CartPole policy of assignment part 1.2: 4 inputs, 5 tanh hidden units, 1 linear output.

Two architectures, chosen by ``bias``: the hidden and the output neurons both have a
bias (31 parameters) or neither has one (25 parameters). The action is
``int(output > 0)``: 1 pushes the cart right, 0 pushes it left.

Parameter vector order (one order, used everywhere: CMA-ES search space, the batched
kernel, the policy files)::

    with bias:    [W1 (5x4, row-major) | b1 (5) | W2 (1x5) | b2 (1)]   31 numbers
    without bias: [W1 (5x4, row-major) | W2 (1x5)]                     25 numbers

This is the order of ``module.parameters()`` (torch's ``parameters_to_vector``), where
row ``j`` of W1 holds the input weights of hidden unit ``j``. The layout, parameter
counts and policy files live in the torch-free ``orlcli.policies.layout`` (re-exported
here), so training and reading policies never import torch.

The module computes in float64 by default. Gymnasium's observations are float32 (its
state is float64); the network casts them up. Computing in float64 makes the
compiled batch kernel and this module agree to the last few bits, so the sign of the
output, hence the action, is the same in both except at outputs within ~1e-15 of 0.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import nn

from orlcli.policies.layout import (
    HIDDEN,
    INPUTS,
    MAX_SEED,
    OUTPUTS,
    Weights,
    flatten,
    n_params,
    parse_policy_document,
    policy_document,
    unflatten,
)

__all__ = [
    "HIDDEN",
    "INPUTS",
    "MAX_SEED",
    "OUTPUTS",
    "MLPPolicy",
    "Weights",
    "flatten",
    "n_params",
    "parse_policy_document",
    "policy_document",
    "unflatten",
]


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
