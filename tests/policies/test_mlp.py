"""The 4-5-1 tanh policy: parameter counts, the documented vector order, actions, policy files."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from orlcli.policies.mlp import (
    MLPPolicy,
    flatten,
    n_params,
    parse_policy_document,
    policy_document,
    unflatten,
)


@pytest.mark.parametrize(("bias", "count"), [(True, 31), (False, 25)])
def test_parameter_counts(bias: bool, count: int) -> None:
    policy = MLPPolicy(bias=bias)
    assert sum(p.numel() for p in policy.parameters()) == count
    assert n_params(bias) == count
    assert (policy.hidden.bias is None) == (policy.output.bias is None) == (not bias)


@pytest.mark.parametrize("bias", [True, False])
def test_vector_order_is_the_documented_one(bias: bool) -> None:
    v = np.arange(n_params(bias), dtype=np.float64) / 100.0
    policy = MLPPolicy.from_vector(v, bias)
    w1 = policy.hidden.weight.detach().numpy()
    w2 = policy.output.weight.detach().numpy()
    # [W1 row-major | b1 | W2 | b2] with bias, [W1 | W2] without
    np.testing.assert_array_equal(w1, v[:20].reshape(5, 4))
    if bias:
        np.testing.assert_array_equal(policy.hidden.bias.detach().numpy(), v[20:25])
        np.testing.assert_array_equal(w2, v[25:30].reshape(1, 5))
        np.testing.assert_array_equal(policy.output.bias.detach().numpy(), v[30:31])
    else:
        np.testing.assert_array_equal(w2, v[20:25].reshape(1, 5))
    np.testing.assert_array_equal(policy.get_vector(), v)
    w = unflatten(v, bias)
    np.testing.assert_array_equal(w.hidden_weight, w1)
    np.testing.assert_array_equal(w.output_weight, w2)
    np.testing.assert_array_equal(flatten(w), v)


@pytest.mark.parametrize("bias", [True, False])
def test_round_trip_random_vectors(bias: bool) -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        v = rng.normal(0, 3, n_params(bias))
        assert np.array_equal(MLPPolicy.from_vector(v, bias).get_vector(), v)
        assert np.array_equal(flatten(unflatten(v, bias)), v)
        back, b, seed = parse_policy_document(policy_document(v, bias, 7))
        assert np.array_equal(back, v)
        assert b is bias
        assert seed == 7


def test_forward_is_the_formula_and_action_is_sign() -> None:
    rng = np.random.default_rng(4)
    v = rng.normal(0, 1, 31)
    w = unflatten(v, True)
    policy = MLPPolicy.from_vector(v, True)
    for _ in range(50):
        s = rng.normal(0, 0.1, 4).astype(np.float32)
        expected = w.output_weight @ np.tanh(w.hidden_weight @ s.astype(np.float64) + w.hidden_bias)
        expected = expected + w.output_bias
        out = policy(torch.as_tensor(s)).item()
        assert out == pytest.approx(float(expected[0]), rel=1e-12, abs=1e-15)
        assert policy.act(s) == int(out > 0)


def test_bias_free_network_is_odd() -> None:
    """f(-s) = -f(s) without biases: the policy is mirror-symmetric (action flips)."""
    rng = np.random.default_rng(5)
    policy = MLPPolicy.from_vector(rng.normal(0, 1, 25), False)
    s = torch.as_tensor(rng.normal(0, 0.1, (100, 4)))
    assert torch.equal(policy(-s), -policy(s))


def _doc(bias: bool = True) -> dict:
    return policy_document(np.linspace(-1, 1, n_params(bias)), bias, None)


HIDDEN_WEIGHT = '"hidden_weight" must be a 5x4 list of finite numbers'
SEED = '"solved_on_reset_seed" must be an integer from 0 to 2'


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda d: d.pop("hidden_weight"), 'missing "hidden_weight"'),
        (lambda d: d.__setitem__("hidden_weight", [[1.0] * 4] * 4), HIDDEN_WEIGHT),
        (lambda d: d.__setitem__("output_weight", [[1.0] * 4]), '"output_weight" must be a 1x5'),
        (lambda d: d.__setitem__("hidden_bias", None), '"hidden_bias" must be a 5 list'),
        (lambda d: d.__setitem__("hidden_bias", [1.0, 2.0]), '"hidden_bias" must be a 5 list'),
        (lambda d: d["architecture"].__setitem__("hidden", 6), '"architecture" must be'),
        (lambda d: d["architecture"].__setitem__("bias", "yes"), r"architecture\.bias"),
        # biases present but bias false
        (lambda d: d["architecture"].__setitem__("bias", False), "must be null when bias is"),
        (lambda d: d.__setitem__("solved_on_reset_seed", -1), SEED),
        (lambda d: d.__setitem__("solved_on_reset_seed", 1.5), SEED),
        (lambda d: d["hidden_weight"][0].__setitem__(0, "x"), HIDDEN_WEIGHT),
        (lambda d: d["hidden_weight"][0].__setitem__(0, True), HIDDEN_WEIGHT),
        # an integer that overflows a float
        (lambda d: d["hidden_weight"][0].__setitem__(0, 10**400), HIDDEN_WEIGHT),
        (lambda d: d["hidden_weight"][0].__setitem__(0, float("nan")), HIDDEN_WEIGHT),
        (lambda d: d["output_bias"].__setitem__(0, float("inf")), '"output_bias" must be a 1 list'),
        (lambda d: d.pop("solved_on_reset_seed"), 'missing "solved_on_reset_seed"'),
        (lambda d: d.__setitem__("solved_on_reset_seed", 2**32), SEED),
        (lambda d: d.__setitem__("solved_on_reset_seed", 10**400), SEED),
    ],
)
def test_malformed_documents_are_refused(mutate, match: str) -> None:
    doc = copy.deepcopy(_doc())
    mutate(doc)
    with pytest.raises(ValueError, match=match):
        parse_policy_document(doc)


def test_refuses_non_objects() -> None:
    for doc in ([], 3, None, "x"):
        with pytest.raises(ValueError, match="the top level must be a JSON object"):
            parse_policy_document(doc)


def test_seed_range_ends_are_accepted() -> None:
    for seed in (0, 2**32 - 1, None):
        doc = _doc()
        doc["solved_on_reset_seed"] = seed
        assert parse_policy_document(doc)[2] == seed


@pytest.mark.slow
def test_layout_lives_in_a_torch_free_module() -> None:
    """mlp re-exports the layout; importing the layout alone does not import torch."""
    import subprocess
    import sys

    from orlcli.policies import layout, mlp

    for name in ("n_params", "flatten", "unflatten", "policy_document", "parse_policy_document"):
        assert getattr(mlp, name) is getattr(layout, name)
    code = (
        "import sys; from orlcli.policies.layout import n_params, parse_policy_document; "
        "import orlcli.envs.cartpole; print(n_params(True), 'torch' in sys.modules)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["31", "False"]
