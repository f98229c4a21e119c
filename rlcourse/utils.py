"""Small helpers shared by every module: random generators."""

from __future__ import annotations

import numpy as np

SeedLike = int | np.random.Generator | None


def as_generator(seed: SeedLike = None) -> np.random.Generator:
    """Return a numpy generator for ``seed``.

    Parameters
    ----------
    seed : int, numpy.random.Generator or None
        A generator is returned unchanged (so that callers can share one stream of numbers);
        an int or None seeds a new PCG64 generator.

    Returns
    -------
    numpy.random.Generator
    """
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(seed)
