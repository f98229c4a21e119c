"""Stepping a deep-RL training loop's environment quickly: CartPole-v1 without its wrappers.

A DQN on CartPole-v1 spends a large share of its time in gymnasium's checking wrappers and in
``CartPoleEnv.step`` building numpy arrays for four numbers. :func:`fast_stepper` returns
:class:`CartPoleStepper` for a plain CartPole-v1 inside harmless wrappers only (the same
arithmetic on Python floats: the same numbers, several times faster) and
:class:`GymStepper`, gymnasium's own ``step``, for anything else: a wrapper that may change
what the agent sees means the environment is stepped as given. :func:`fast_vector_env` does the
same for gymnasium's numpy-vectorised CartPole-v1 (the lock-step copies of A2C, PPO and
REINFORCE), :class:`CartPoleVectorStepper`. :func:`one_blas_thread` keeps numpy's small matrix
products on one thread while a loop trains.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.classic_control.cartpole import CartPoleEnv, CartPoleVectorEnv

from rlcourse.stepping import HARMLESS_WRAPPERS, wrappers_of

__all__ = [
    "CartPoleStepper",
    "CartPoleVectorStepper",
    "GymStepper",
    "fast_stepper",
    "fast_vector_env",
    "one_blas_thread",
    "openblas",
]


@functools.cache
def openblas() -> ctypes.CDLL | None:
    """The OpenBLAS that numpy's wheels ship (its thread count can be read and set), or
    ``None`` when numpy uses another BLAS."""
    lib = None
    folder = os.path.join(os.path.dirname(np.__file__), os.pardir, "numpy.libs")
    for path in glob.glob(os.path.join(folder, "*openblas*")):
        try:
            candidate = ctypes.CDLL(path)
            candidate.scipy_openblas_get_num_threads64_.restype = ctypes.c_int
            lib = candidate
        except (OSError, AttributeError):
            continue
    return lib


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run numpy's matrix products on one thread while training.

    The products of a DQN, PPO or REINFORCE are small (a minibatch times a 64- or 128-wide
    layer): threads cannot speed them up, and on a busy machine OpenBLAS's threads wait on
    each other and make every update many times slower. ``OPENBLAS_NUM_THREADS=1`` does this
    for a whole process (``make``, ``rlcourse check`` and the grader's kernels set it); here it
    is done for the training loop only, through :func:`openblas`, so that a trainer run in a
    plain JupyterLab kernel is as fast. Nothing happens if that library is not found.
    """
    lib = openblas()
    if lib is None:
        yield
        return
    before = lib.scipy_openblas_get_num_threads64_()
    lib.scipy_openblas_set_num_threads64_(1)
    try:
        yield
    finally:
        lib.scipy_openblas_set_num_threads64_(before)


_CARTPOLE_CONSTANTS = ("gravity", "masspole", "total_mass", "length", "polemass_length",
                       "force_mag", "tau")  # fmt: skip


class GymStepper:
    """The environment of a training loop, stepped by gymnasium: ``reset`` gives the
    observation, ``step`` the observation, reward, terminated and truncated."""

    def __init__(self, env: gym.Env) -> None:
        self.env = env

    def reset(self, seed: int | None = None) -> Any:
        return self.env.reset(seed=seed)[0]

    def step(self, action: int) -> tuple[Any, float, bool, bool]:
        obs, reward, terminated, truncated, _ = self.env.step(action)
        return obs, float(reward), bool(terminated), bool(truncated)


class CartPoleStepper(GymStepper):
    """A plain CartPole-v1 stepped without gymnasium's wrappers and checks: the arithmetic of
    ``CartPoleEnv.step`` in its order, on Python floats, with numpy's cos and sin, and the
    TimeLimit's count (``tests/test_dqn.py`` checks it against gymnasium step by step). Start
    states come from the environment's own seeded ``reset``."""

    def __init__(self, env: gym.Env, limit: float) -> None:
        super().__init__(env)
        self.limit = limit
        base = env.unwrapped
        self.physics = tuple(float(getattr(base, k)) for k in _CARTPOLE_CONSTANTS)
        self.thresholds = (float(base.x_threshold), float(base.theta_threshold_radians))
        self.state = [0.0] * 4
        self.elapsed = 0

    def reset(self, seed: int | None = None) -> Any:
        obs = super().reset(seed)
        self.state = [float(v) for v in self.env.unwrapped.state]
        self.elapsed = 0
        return obs

    def step(self, action: int) -> tuple[Any, float, bool, bool]:
        x_max, theta_max = self.thresholds
        theta = self.state[2]
        self.state = x, _, theta, _ = _euler_step(
            self.physics, *self.state, action, float(np.cos(theta)), float(np.sin(theta))
        )
        terminated = x < -x_max or x > x_max or theta < -theta_max or theta > theta_max
        self.elapsed += 1
        return self.state, 1.0, terminated, self.elapsed >= self.limit


def _euler_step(
    physics: tuple[float, ...],
    x: float,
    x_dot: float,
    theta: float,
    theta_dot: float,
    action: int,
    costheta: float,
    sintheta: float,
) -> list[float]:
    """``CartPoleEnv.step``'s equations of motion and Euler update on Python floats, in its
    order of operations (Python floats are IEEE doubles, rounded as numpy's float64 are); the
    cosine and sine come from numpy, as the environment's do."""
    gravity, masspole, total_mass, length, polemass_length, force_mag, tau = physics
    force = force_mag if action == 1 else -force_mag
    temp = (force + polemass_length * (theta_dot * theta_dot) * sintheta) / total_mass
    thetaacc = (gravity * sintheta - costheta * temp) / (
        length * (4.0 / 3.0 - masspole * (costheta * costheta) / total_mass)
    )
    xacc = temp - polemass_length * thetaacc * costheta / total_mass
    return [
        x + tau * x_dot,
        x_dot + tau * xacc,
        theta + tau * theta_dot,
        theta_dot + tau * thetaacc,
    ]


def fast_stepper(env: gym.Env) -> GymStepper:
    """How a training loop steps ``env``: gymnasium's ``step``, or :class:`CartPoleStepper` for a
    plain CartPole-v1 — ``CartPoleEnv`` with Euler integration and a reward of 1 per step,
    inside gymnasium's own checking and time-limit wrappers only
    (:data:`~rlcourse.stepping.HARMLESS_WRAPPERS`)."""
    if not all(w in HARMLESS_WRAPPERS for w in wrappers_of(env)):
        return GymStepper(env)
    base = env.unwrapped
    plain = (
        type(base) is CartPoleEnv
        and base.kinematics_integrator == "euler"
        and not getattr(base, "_sutton_barto_reward", False)
        and base.render_mode is None
    )
    if not plain:
        return GymStepper(env)
    limit, wrapped = np.inf, env
    while isinstance(wrapped, gym.Wrapper):
        if isinstance(wrapped, gym.wrappers.TimeLimit):
            limit = min(limit, wrapped._max_episode_steps)
        wrapped = wrapped.env
    return CartPoleStepper(env, limit)


class CartPoleVectorStepper(gym.vector.VectorWrapper):
    """gymnasium's numpy CartPole-v1 vector environment stepped without its action check.

    ``CartPoleVectorEnv.step`` spends most of its time checking that the actions lie in the
    action space and building small arrays; on the eight copies of A2C and PPO that is several
    times the physics. This ``step`` is that method's arithmetic on the environment's own
    float64 state, every number from the same floating-point operations in the same order
    (fewer, larger numpy calls, or Python floats for a few copies): the same observations,
    rewards, terminations,
    truncations and next-step auto-resets (drawn from the environment's own generator), so a
    seeded run gives the same numbers (``tests/test_actor_critic.py`` checks it against
    gymnasium step by step). The actions must be valid (0 or 1 per copy): they are not checked.
    ``reset`` and everything else are the environment's.
    """

    #: Up to this many copies, the physics runs on Python floats (fewer, cheaper operations
    #: than numpy's calls on short arrays), beyond it on the arrays.
    FLOAT_LOOP_UP_TO = 16

    def __init__(self, env: gym.vector.VectorEnv) -> None:
        super().__init__(env)
        self.physics = tuple(float(getattr(env, k)) for k in _CARTPOLE_CONSTANTS)

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        e = self.env
        if e.state is None:
            raise RuntimeError("reset() before step()")
        if e.num_envs <= self.FLOAT_LOOP_UP_TO:
            state, terminated = self._physics_floats(np.asarray(actions))
        else:
            state, terminated = self._physics_arrays(np.asarray(actions))
        e.state = state
        e.steps += 1
        truncated = e.steps >= e.max_episode_steps
        reward = np.ones(e.num_envs, dtype=np.float32)
        reset = e.prev_done
        if reset.any():  # gymnasium draws 0 numbers otherwise: its generator stays the same
            state[:, reset] = e.np_random.uniform(low=e.low, high=e.high, size=(4, reset.sum()))
            e.steps[reset] = 0
            reward[reset] = 0.0
            terminated[reset] = False
            truncated[reset] = False
        e.prev_done = terminated | truncated
        return state.T.astype(np.float32), reward, terminated, truncated, {}

    def _physics_arrays(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        e = self.env
        x, x_dot, theta, theta_dot = e.state
        # sign(action - 1/2) * force_mag for actions 0 and 1, in one look-up
        force = np.array((-e.force_mag, e.force_mag))[actions]
        costheta = np.cos(theta)
        sintheta = np.sin(theta)
        temp = (force + e.polemass_length * np.square(theta_dot) * sintheta) / e.total_mass
        thetaacc = (e.gravity * sintheta - costheta * temp) / (
            e.length * (4.0 / 3.0 - e.masspole * np.square(costheta) / e.total_mass)
        )
        xacc = temp - e.polemass_length * thetaacc * costheta / e.total_mass
        # Euler's four updates (x + tau * x_dot, ...) as one product and one sum
        state = e.state + e.tau * np.array((x_dot, xacc, theta_dot, thetaacc))
        # |x| > x_max is x < -x_max or x > x_max
        terminated = (np.abs(state[0]) > e.x_threshold) | (
            np.abs(state[2]) > e.theta_threshold_radians
        )
        return state, terminated

    def _physics_floats(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # The same numbers as _physics_arrays, copy by copy (see _euler_step); cos and sin
        # stay numpy's, on the whole row.
        e, physics = self.env, self.physics
        x_max, theta_max = e.x_threshold, e.theta_threshold_radians
        cos, sin = np.cos(e.state[2]).tolist(), np.sin(e.state[2]).tolist()
        rows = [
            _euler_step(physics, x, x_dot, theta, theta_dot, a, c, s)
            for x, x_dot, theta, theta_dot, a, c, s in zip(
                *e.state.tolist(), actions.tolist(), cos, sin, strict=True
            )
        ]
        terminated = [
            x < -x_max or x > x_max or theta < -theta_max or theta > theta_max
            for x, _, theta, _ in rows
        ]
        return np.array(tuple(zip(*rows, strict=True))), np.array(terminated)


def fast_vector_env(envs: gym.vector.VectorEnv) -> gym.vector.VectorEnv:
    """How a training loop steps the vector environment ``envs``:
    :class:`CartPoleVectorStepper` for gymnasium's own plain ``CartPoleVectorEnv`` (Euler
    integration, a reward of 1 per step, no rendering, no wrapper), ``envs`` itself for
    anything else."""
    plain = (
        type(envs) is CartPoleVectorEnv
        and envs.kinematics_integrator == "euler"
        and not envs._sutton_barto_reward
        and envs.render_mode is None
    )
    return CartPoleVectorStepper(envs) if plain else envs
