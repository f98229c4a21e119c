"""Tests for rlcourse.bandits against the figures of Sutton & Barto (2018), chapter 2."""

from __future__ import annotations

import numpy as np
import pytest

from rlcourse import bandits
from rlcourse.bandits import make_testbed, parameter_study, run_testbed

pytestmark = pytest.mark.filterwarnings("error")


@pytest.fixture(scope="module")
def figure_2_2() -> dict[float, tuple[np.ndarray, np.ndarray]]:
    # The book's setting: 2000 problems x 1000 steps, sample averages, Q_1 = 0.
    return {eps: run_testbed(epsilon=eps, seed=0) for eps in (0.0, 0.01, 0.1)}


def test_make_testbed() -> None:
    tb = make_testbed(10, 2000, seed=0)
    assert isinstance(tb, bandits.Testbed)
    assert tb.q_star.shape == (2000, 10) and tb.k == 10 and tb.n_problems == 2000
    # q*(a) ~ N(0, 1) (S&B §2.3).
    assert abs(tb.q_star.mean()) < 0.05 and abs(tb.q_star.std() - 1.0) < 0.05
    np.testing.assert_array_equal(tb.optimal_action, tb.q_star.argmax(axis=1))
    np.testing.assert_array_equal(make_testbed(seed=3).q_star, make_testbed(seed=3).q_star)
    assert make_testbed(4, 100, seed=0, mean=4.0).q_star.mean() == pytest.approx(4.0, abs=0.25)


def test_pull_is_noisy_around_q_star() -> None:
    tb = make_testbed(5, 20000, seed=1)
    rewards = tb.pull(np.zeros(20000, dtype=int), rng=2)
    noise = rewards - tb.q_star[:, 0]
    assert abs(noise.mean()) < 0.03 and abs(noise.std() - 1.0) < 0.03


def test_figure_2_2_epsilon_greedy(figure_2_2: dict) -> None:
    # Figure 2.2: at step 1000, ε = 0.1 earns ≈ 1.4 and picks the best arm ≈ 80% of the time;
    # greedy earns ≈ 1.0 and is optimal in about a third of the problems; ε = 0.01 is between.
    reward = {eps: r[-100:].mean() for eps, (r, _) in figure_2_2.items()}
    optimal = {eps: o[-100:].mean() for eps, (_, o) in figure_2_2.items()}
    assert 1.30 < reward[0.1] < 1.45
    assert 0.75 < optimal[0.1] < 0.85
    assert 0.95 < reward[0.0] < 1.10
    assert 0.28 < optimal[0.0] < 0.40
    assert reward[0.0] < reward[0.01] < reward[0.1]
    assert optimal[0.0] < optimal[0.01] < optimal[0.1]
    # Everyone starts at ≈ 0 reward (the mean of q*) and ≈ 1/k optimal.
    r, o = figure_2_2[0.1]
    assert r.shape == o.shape == (1000,)
    assert abs(r[0]) < 0.1 and abs(o[0] - 0.1) < 0.03


def test_runs_are_reproducible_and_sizeable() -> None:
    a = run_testbed(epsilon=0.1, n_steps=50, n_runs=100, seed=5)
    b = run_testbed(epsilon=0.1, n_steps=50, n_runs=100, seed=5)
    np.testing.assert_array_equal(a[0], b[0])
    assert a[0].shape == (50,)
    tb = make_testbed(3, 40, seed=0)
    r, o = run_testbed(testbed=tb, epsilon=0.2, n_steps=20, seed=1)
    assert r.shape == (20,) and np.all((o >= 0) & (o <= 1))


def test_figure_2_3_optimistic_initial_values() -> None:
    # Figure 2.3: greedy with Q_1 = 5, α = 0.1 spikes at step 11 (every arm has been tried
    # once and the best looks best) and ends above realistic ε = 0.1, Q_1 = 0, α = 0.1.
    tb = make_testbed(seed=1)
    _, optimistic = run_testbed(testbed=tb, initial_value=5.0, step_size=0.1, seed=2)
    _, realistic = run_testbed(testbed=tb, epsilon=0.1, step_size=0.1, seed=2)
    assert optimistic[10] > 0.35 and optimistic[10] > 2 * optimistic[5:10].max()
    assert optimistic[-100:].mean() > realistic[-100:].mean() + 0.05


def test_figure_2_4_ucb() -> None:
    # Figure 2.4: UCB (c = 2) beats ε-greedy (ε = 0.1) after the first steps, with a spike at
    # step 11 when the arms tried once are compared for the first time.
    tb = make_testbed(seed=2)
    ucb, _ = run_testbed("ucb", c=2.0, testbed=tb, seed=3)
    eps, _ = run_testbed(epsilon=0.1, testbed=tb, seed=3)
    assert ucb[-500:].mean() > eps[-500:].mean() + 0.05
    assert ucb[10] > 0.9 and ucb[10] > ucb[11] + 0.1
    assert np.all(np.abs(ucb[:10]) < 0.15)


def test_figure_2_5_gradient_bandit_baseline() -> None:
    # Figure 2.5 (q* mean +4): the baseline matters, ≈ 80% optimal with it vs ≈ 50% without.
    tb = make_testbed(seed=3, mean=4.0)
    _, with_baseline = run_testbed("gradient", alpha=0.1, testbed=tb, seed=4)
    _, without = run_testbed("gradient", alpha=0.1, baseline=False, testbed=tb, seed=4)
    assert 0.72 < with_baseline[-100:].mean() < 0.9
    assert 0.35 < without[-100:].mean() < 0.62


def test_softmax_selection() -> None:
    r, o = run_testbed("softmax", temperature=0.2, n_runs=500, seed=5)
    assert r[-200:].mean() > 1.2 and o[-200:].mean() > 0.6
    with pytest.raises(ValueError, match="temperature"):
        run_testbed("softmax", temperature=0.0, n_runs=10, n_steps=5)


def test_nonstationary_walk_favours_constant_step_size() -> None:
    # Exercise 2.5: all q*(a) start equal and drift (σ = 0.01 per step); a constant α = 0.1
    # tracks better than sample averages. Measured over steps 1001-2000 (300 problems):
    # ≈ 0.54 vs 0.37 optimal, 0.44 vs 0.38 reward.
    tb = bandits.Testbed(np.zeros((300, 10)))
    kwargs = dict(testbed=tb, epsilon=0.1, walk_std=0.01, n_steps=2000)
    sample_avg, opt_avg = run_testbed(**kwargs, seed=7)
    constant, opt_const = run_testbed(**kwargs, step_size=0.1, seed=7)
    assert constant[-1000:].mean() > sample_avg[-1000:].mean() + 0.03
    assert opt_const[-1000:].mean() > opt_avg[-1000:].mean() + 0.08
    np.testing.assert_array_equal(tb.q_star, 0.0)  # the testbed is copied, not drifted


def test_parameter_study_figure_2_6() -> None:
    # Figure 2.6: ε-greedy peaks at intermediate ε (1/16 .. 1/8 region) over 1000 steps.
    values = [1 / 128, 1 / 16, 1 / 2]
    study = parameter_study("epsilon_greedy", values, n_runs=400, seed=8)
    assert study.shape == (3,)
    assert study[1] > study[0] and study[1] > study[2]
    with pytest.raises(ValueError, match="unknown method"):
        parameter_study("nope", [1.0])


def test_unknown_method() -> None:
    with pytest.raises(ValueError, match="unknown method"):
        run_testbed("thompson")
