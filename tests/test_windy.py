"""Tests for rlcourse.envs.windy (Sutton & Barto Example 6.5, Exercises 6.9 and 6.10)."""

from __future__ import annotations

import warnings
from collections import deque

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rlcourse.envs  # noqa: F401  (registers the rlcourse/ ids)
from rlcourse.envs.windy import WindyGridWorld

pytestmark = pytest.mark.filterwarnings("error")


def shortest_path_length(env: WindyGridWorld) -> int:
    """Breadth-first search over the P table (any positive-probability outcome)."""
    dist = {env.start_state: 0}
    queue = deque([env.start_state])
    while queue:
        s = queue.popleft()
        if s == env.goal_state:
            return dist[s]
        for a in range(env.action_space.n):
            for p, s2, _, _ in env.P[s][a]:
                if p > 0 and s2 not in dist:
                    dist[s2] = dist[s] + 1
                    queue.append(s2)
    raise AssertionError("goal unreachable")


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"king_moves": True, "stay": True, "stochastic_wind": True, "render_mode": "ansi"}],
)
def test_check_env_without_warnings(kwargs: dict) -> None:
    env = gymnasium.make("rlcourse/WindyGridWorld-v0", **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"king_moves": True, "stay": True, "stochastic_wind": True, "render_mode": "ansi"}],
)
def test_check_env_bare_instance(kwargs: dict) -> None:
    # A bare instance has no spec, so the checker would warn that it cannot re-make it in
    # other render modes; the registered id above covers those.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(WindyGridWorld(**kwargs), skip_render_check=True)


def test_layout_of_example_6_5() -> None:
    env = WindyGridWorld()
    assert env.observation_space.n == 70 and env.action_space.n == 4
    np.testing.assert_array_equal(env.wind, [0, 0, 0, 1, 1, 1, 2, 2, 1, 0])
    assert env.reset(seed=0)[0] == 30  # start (3, 0)
    assert env.goal_state == 37  # goal (3, 7)


def test_optimal_path_takes_15_steps() -> None:
    # Example 6.5: the greedy policy found by SARSA, an optimal one, takes 15 time steps.
    assert shortest_path_length(WindyGridWorld()) == 15


def test_kings_moves_take_7_steps() -> None:
    # Exercise 6.9: with the eight king's moves the shortest episode is 7 steps; a ninth
    # "stay" action does not shorten it.
    assert shortest_path_length(WindyGridWorld(king_moves=True)) == 7
    assert shortest_path_length(WindyGridWorld(king_moves=True, stay=True)) == 7


def test_wind_shifts_moves_upwards() -> None:
    env = WindyGridWorld()
    right = 1
    # From (3, 3) (wind 1) moving right lands on (2, 4); from (3, 6) (wind 2) on (1, 7).
    assert env.P[33][right] == [(1.0, 24, -1.0, False)]
    assert env.P[36][right] == [(1.0, 17, -1.0, False)]
    # Down in a wind-1 column cancels out; up near the top is clipped at row 0.
    assert env.P[34][2] == [(1.0, 34, -1.0, False)]
    assert env.P[7][0] == [(1.0, 7, -1.0, False)]
    # Entering the goal ends the episode; the goal is absorbing with no reward.
    assert env.P[56][right] == [(1.0, 37, -1.0, True)]
    assert env.P[47][2] == [(1.0, 37, -1.0, True)]
    assert env.P[37][0] == [(1.0, 37, 0.0, True)]


def test_actions_follow_cliffwalking_order() -> None:
    env = WindyGridWorld()
    s = 4 * 10 + 1  # (4, 1), no wind
    assert [env.P[s][a][0][1] for a in range(4)] == [31, 42, 51, 40]  # up right down left


def test_stochastic_wind_probabilities() -> None:
    env = WindyGridWorld(stochastic_wind=True)
    for s in range(70):
        for a in range(4):
            assert sum(p for p, *_ in env.P[s][a]) == pytest.approx(1.0)
    assert len(env.P[30][1]) == 1  # no wind in column 0: deterministic
    assert sorted(s2 for _, s2, *_ in env.P[35][0]) == [5, 15, 25]  # wind 1 +- 1, then up


def test_step_follows_the_table_and_truncates_via_registration() -> None:
    env = gymnasium.make("rlcourse/WindyGridWorld-v0")
    obs, _ = env.reset(seed=0)
    obs, r, terminated, truncated, _ = env.step(1)
    assert (obs, r, terminated, truncated) == (31, -1.0, False, False)
    assert env.spec.max_episode_steps == 1000


def test_invalid_arguments() -> None:
    with pytest.raises(ValueError, match="king_moves"):
        WindyGridWorld(stay=True)
    with pytest.raises(ValueError, match="outside"):
        WindyGridWorld(goal=(9, 9))
    text = WindyGridWorld(render_mode="ansi").render()
    assert text.splitlines()[3] == "@ . . . . . . G . ."  # the agent stands on S
