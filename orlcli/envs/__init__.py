"""Environments: RiverSwim, CartPole batch evaluation, double-pole balancing (compiled kernel).

``register_envs`` registers the Gymnasium versions: ``orl/RiverSwim-v0``
(``riverswim_env``) and ``orl/DoublePole-v0`` (``doublepole_env``, over the
``doublepole`` kernel).
"""

from __future__ import annotations


def register_envs() -> None:
    """Register this package's Gymnasium environments (idempotent; imports gymnasium)."""
    import gymnasium

    registry = gymnasium.envs.registration.registry
    if "orl/RiverSwim-v0" not in registry:
        gymnasium.register("orl/RiverSwim-v0", entry_point="orlcli.envs.riverswim_env:RiverSwimEnv")
    if "orl/DoublePole-v0" not in registry:
        # The env also truncates at 1000 steps itself; this makes the limit visible in env.spec.
        gymnasium.register(
            "orl/DoublePole-v0",
            entry_point="orlcli.envs.doublepole_env:DoublePoleEnv",
            max_episode_steps=1000,
        )
