"""Environments: RiverSwim, CartPole batch evaluation (and their Gymnasium registrations)."""

from __future__ import annotations


def register_envs() -> None:
    """Register this package's Gymnasium environments (idempotent; imports gymnasium)."""
    import gymnasium

    registry = gymnasium.envs.registration.registry
    if "orl/RiverSwim-v0" not in registry:
        gymnasium.register("orl/RiverSwim-v0", entry_point="orlcli.envs.riverswim_env:RiverSwimEnv")
