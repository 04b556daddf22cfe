"""Environments: RiverSwim, CartPole batch evaluation, double-pole balancing (compiled kernel).

Importing this package registers the Gymnasium versions, the way Gymnasium's own
plugins do: ``orl/RiverSwim-v0`` (``riverswim_env``) and ``orl/DoublePole-v0``
(``doublepole_env``, over the ``doublepole`` kernel). Any of these then works::

    import orlcli.envs
    env = gymnasium.make("orl/RiverSwim-v0")

    env = gymnasium.make("orlcli.envs:orl/RiverSwim-v0")  # Gymnasium imports the package

    gymnasium.register_envs(orlcli.envs)  # marks the import as used for linters and IDEs

The registration names its entry points as strings, so only ``gymnasium`` itself is
imported here: an environment's module is loaded by the first ``gymnasium.make``.
``orl --help`` never imports this package (engines import it inside their commands).
"""

from __future__ import annotations

import gymnasium

RIVERSWIM_ID = "orl/RiverSwim-v0"
DOUBLEPOLE_ID = "orl/DoublePole-v0"


def register_envs() -> None:
    """Register this package's Gymnasium environments; importing the package already did.

    Idempotent: an id that is already registered is left as it is, so calling this
    again (or after ``import orlcli.envs``) gives no "Overriding environment" warning.
    It re-registers an id that was removed from ``gymnasium.registry``.
    """
    registry = gymnasium.registry
    if RIVERSWIM_ID not in registry:
        gymnasium.register(RIVERSWIM_ID, entry_point="orlcli.envs.riverswim_env:RiverSwimEnv")
    if DOUBLEPOLE_ID not in registry:
        # The env also truncates at 1000 steps itself; this makes the limit visible in env.spec.
        gymnasium.register(
            DOUBLEPOLE_ID,
            entry_point="orlcli.envs.doublepole_env:DoublePoleEnv",
            max_episode_steps=1000,
        )


register_envs()
