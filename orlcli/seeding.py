"""One path for randomness: a run seed becomes a ``SeedSequence``, spawned per run or trial.

No global random state is touched. Child ``i`` of a seed is the same whatever the
number of workers, so results do not depend on how work is scheduled.
"""

from __future__ import annotations

import secrets

import numpy as np

#: Seeds are unsigned 32-bit so every library (pycma, gymnasium, torch) accepts them.
MAX_SEED = 2**32 - 1


def resolve_seed(seed: int | None) -> int:
    """The user's seed, or a fresh one from the OS when none was given (recorded in the summary)."""
    return secrets.randbits(32) if seed is None else int(seed)


def child_sequences(seed: int, n: int, *path: int) -> list[np.random.SeedSequence]:
    """``n`` independent child sequences of ``seed``; ``path`` selects a sub-stream first.

    ``child_sequences(seed, 10, 1)`` gives the 10 children of stream 1 of ``seed``:
    use different paths for things that must not share draws (say, variants).
    """
    root = np.random.SeedSequence(seed, spawn_key=tuple(path))
    return root.spawn(n)


def generator(seq: np.random.SeedSequence) -> np.random.Generator:
    """A PCG64 generator on a seed sequence."""
    return np.random.Generator(np.random.PCG64(seq))


def int_seed(seq: np.random.SeedSequence) -> int:
    """A 32-bit integer seed drawn from a sequence, for libraries that want an int."""
    return int(seq.generate_state(1, dtype=np.uint32)[0])
