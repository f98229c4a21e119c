"""Small environments with known dynamics, registered under the ``rlcourse/`` namespace.

Every environment here is a :class:`gymnasium.Env` with ``Discrete`` spaces that exposes the
toy-text transition table ``P[s][a] = [(prob, next_state, reward, terminated)]``, so that
:meth:`rlcourse.mdp.TabularMDP.from_env` and the planning code treat it like FrozenLake.
"""

from __future__ import annotations

import gymnasium

from rlcourse.envs.gridworld import GridWorld
from rlcourse.envs.random_walk import RandomWalk
from rlcourse.envs.windy import WindyGridWorld

__all__ = ["GridWorld", "RandomWalk", "WindyGridWorld"]

_REGISTRY = {
    "rlcourse/GridWorld-v0": ("rlcourse.envs.gridworld:GridWorld", 100),
    "rlcourse/RandomWalk-v0": ("rlcourse.envs.random_walk:RandomWalk", 1000),
    "rlcourse/WindyGridWorld-v0": ("rlcourse.envs.windy:WindyGridWorld", 1000),
}

for _env_id, (_entry_point, _max_steps) in _REGISTRY.items():
    # Importing twice (autoreload, a notebook re-run) must not re-register: gymnasium warns then.
    if _env_id not in gymnasium.registry:
        gymnasium.register(id=_env_id, entry_point=_entry_point, max_episode_steps=_max_steps)
