"""Tests for rlcourse.prediction against Sutton & Barto (2018), chapters 5, 6, 7 and 12."""

from __future__ import annotations

import numpy as np
import pytest

from rlcourse import prediction as P
from rlcourse import random_walk_experiments as rw
from rlcourse.envs.random_walk import RandomWalk
from rlcourse.random_walk_engine import Walks, run_batched
from rlcourse.rollout import Episode

pytestmark = pytest.mark.filterwarnings("error")

ALPHAS = np.round(np.arange(0.1, 1.01, 0.1), 2)


def walk_runs(n_runs: int, n_episodes: int, n_states: int, seed: int) -> list[list]:
    rng = np.random.default_rng(seed)
    return [
        rw.random_walk_episodes(n_episodes, n_states=n_states, seed=rng) for _ in range(n_runs)
    ]


def engine(method: str, runs: list[list], alphas: list[float], v0: np.ndarray, **kw) -> np.ndarray:
    """Final values of the vectorised experiment engine, shape (runs, alphas, states)."""
    V, _ = run_batched(method, Walks.from_episodes(runs), np.asarray(alphas), v0, **kw)
    return V


# ------------------------------------------------------------------ returns and Monte Carlo


def test_first_and_every_visit_returns() -> None:
    # G_3 = 4, G_2 = 3 + .5*4 = 5, G_1 = 2 + .5*5 = 4.5, G_0 = 1 + .5*4.5 = 3.25 (eq. 3.9).
    states, rewards = [0, 1, 0, 2, 9], [1.0, 2.0, 3.0, 4.0]
    s, G = P.every_visit_returns(states, rewards, 0.5)
    np.testing.assert_array_equal(s, [0, 1, 0, 2])
    np.testing.assert_allclose(G, [3.25, 4.5, 5.0, 4.0])
    s, G = P.first_visit_returns(states, rewards, 0.5)
    np.testing.assert_array_equal(s, [0, 1, 2])
    np.testing.assert_allclose(G, [3.25, 4.5, 4.0])
    np.testing.assert_allclose(P.returns_to_go([1.0, 1.0], 0.5, bootstrap=4.0), [2.5, 3.0])


def test_mc_prediction_first_versus_every_visit() -> None:
    episodes = [([0, 1, 0, 2, 9], [1.0, 2.0, 3.0, 4.0]), ([0, 9], [7.0])]
    first = P.mc_prediction(episodes, 10, gamma=0.5)
    every = P.mc_prediction(episodes, 10, gamma=0.5, first_visit=False)
    assert first[0] == pytest.approx((3.25 + 7.0) / 2)
    assert every[0] == pytest.approx((3.25 + 5.0 + 7.0) / 3)
    assert first[1] == every[1] == pytest.approx(4.5)
    assert first[5] == 0.0  # unvisited keeps its initial value
    const = P.mc_prediction(episodes, 10, gamma=0.5, alpha=0.5, initial_value=1.0)
    # V(0): 1 -> 1 + .5 (3.25 - 1) = 2.125 -> 2.125 + .5 (7 - 2.125) = 4.5625 (eq. 6.1).
    assert const[0] == pytest.approx(4.5625)


def test_accepts_rollout_episodes_and_tuples() -> None:
    ep = Episode(
        observations=np.array([1, 2, 3]),
        actions=np.array([0, 0]),
        rewards=np.array([0.0, 1.0]),
        terminated=True,
        truncated=False,
    )
    as_tuple = (np.array([1, 2]), np.array([0.0, 1.0]))
    for f in (P.mc_prediction, P.batch_mc, P.certainty_equivalence):
        np.testing.assert_allclose(f([ep], 4), f([as_tuple], 4))
    np.testing.assert_allclose(
        P.td0_prediction([ep], 4, alpha=0.5), P.td0_prediction([as_tuple], 4, alpha=0.5)
    )
    with pytest.raises(ValueError, match="final state"):
        P.td0_prediction([(np.array([1, 2]), np.array([0.0, 1.0]), False)], 4, alpha=0.5)
    with pytest.raises(TypeError, match="episode"):
        P.mc_prediction([(1, 2, 3, 4)], 4)


# ------------------------------------------------------------------ TD(0)


def test_td0_update_terminal_does_not_bootstrap() -> None:
    # S&B eq. 6.2 with V(terminal) = 0, whatever the table holds at s_next.
    V = np.array([1.0, 10.0])
    delta = P.td0_update(V, 0, 2.0, 1, True, 0.5, 0.9)
    assert delta == pytest.approx(1.0)
    assert V[0] == pytest.approx(1.5)


def test_td0_update_truncated_bootstraps() -> None:
    V = np.array([1.0, 10.0])
    delta = P.td0_update(V, 0, 2.0, 1, False, 0.5, 0.9)
    assert delta == pytest.approx(2.0 + 9.0 - 1.0)
    assert V[0] == pytest.approx(1.0 + 0.5 * 10.0)
    assert V[1] == 10.0


def test_td0_prediction_by_hand() -> None:
    # Two steps, then termination: V(0) <- 0 + .5 (0 + V(1)), then V(1) <- 4 + .5 (1 - 4).
    V = P.td0_prediction([([0, 1, 2], [0.0, 1.0])], 3, alpha=0.5, initial_value=[0.0, 4.0, 8.0])
    np.testing.assert_allclose(V, [2.0, 2.5, 8.0])
    truncated = P.td0_prediction(
        [([0, 1], [1.0], False)], 2, alpha=1.0, gamma=0.5, initial_value=[0.0, 10.0]
    )
    assert truncated[0] == pytest.approx(6.0)


# ------------------------------------------------------------------ batch updating, Example 6.4


def test_example_6_4_data() -> None:
    episodes = P.example_6_4_episodes()
    assert len(episodes) == 8
    assert sum(rewards.sum() for _, rewards in episodes) == 6
    assert P.EXAMPLE_6_4_STATE_NAMES == ("A", "B", "terminal")


def test_example_6_4_batch_td_versus_batch_mc() -> None:
    # Example 6.4: batch TD(0) gives V(A) = V(B) = 3/4, batch MC gives V(A) = 0, V(B) = 3/4.
    episodes = P.example_6_4_episodes()
    A, B = 0, 1
    td = P.batch_td0(episodes, 3)
    assert td[A] == pytest.approx(0.75, abs=1e-12) and td[B] == pytest.approx(0.75, abs=1e-12)
    mc = P.batch_mc(episodes, 3)
    assert mc[A] == pytest.approx(0.0, abs=1e-12) and mc[B] == pytest.approx(0.75, abs=1e-12)
    # The same fixed point with the book's small constant step size, and in closed form.
    np.testing.assert_allclose(P.batch_td0(episodes, 3, alpha=0.01), [0.75, 0.75, 0.0])
    np.testing.assert_allclose(P.certainty_equivalence(episodes, 3), [0.75, 0.75, 0.0])


def test_batch_td_equals_certainty_equivalence_on_random_walk_data() -> None:
    episodes = rw.random_walk_episodes(15, seed=3)
    v0 = np.full(7, 0.5)
    np.testing.assert_allclose(
        P.batch_td0(episodes, 7, initial_value=v0, tol=1e-13),
        P.certainty_equivalence(episodes, 7, initial_value=v0),
        atol=1e-10,
    )
    with pytest.raises(RuntimeError, match="diverged"):
        P.batch_td0(episodes, 7, alpha=5.0)


def test_figure_6_2_batch_td_beats_batch_mc() -> None:
    # Figure 6.2: under batch training TD(0) stays below constant-α MC, e.g. about 0.04 vs
    # 0.05-0.06 after 100 episodes. Measured with seed 0: 0.041 vs 0.053 (mean over
    # episodes 10..100: 0.060 vs 0.084).
    td = rw.batch_random_walk("td", n_runs=100, seed=0)
    mc = rw.batch_random_walk("mc", n_runs=100, seed=0)
    assert td.shape == mc.shape == (100,)
    assert td[9:].mean() < 0.8 * mc[9:].mean()
    assert 0.02 < td[-1] < 0.07 and td[-1] < mc[-1]


# ------------------------------------------------------------------ Example 6.2


def test_random_walk_episodes() -> None:
    episodes = rw.random_walk_episodes(200, seed=0)
    for states, rewards in episodes:
        assert states[0] == 3 and states[-1] in (0, 6)
        assert np.all(np.abs(np.diff(states)) == 1)
        assert np.all((states[1:-1] >= 1) & (states[1:-1] <= 5))
        assert rewards.sum() == float(states[-1] == 6) and len(rewards) == len(states) - 1
    mean_length = np.mean([len(r) for _, r in episodes])
    assert mean_length == pytest.approx(9.0, rel=0.15)  # expected length from C is 3 * 3


def test_example_6_2_td_beats_mc() -> None:
    # Example 6.2 (right): V(s) = 0.5 initially, RMS error over the 5 states averaged over
    # 100 runs. TD(0) at its best α (0.05) ends below MC at its best α after 100 episodes.
    # Measured (seed 0): TD α=.05/.1/.15 -> 0.039, 0.057, 0.070; MC α=.01..04 -> 0.096,
    # 0.079, 0.089, 0.101 (the book's figure: TD ≈ 0.05, MC ≈ 0.1).
    td = rw.random_walk_rms_curves("td", [0.05, 0.1, 0.15], seed=0)
    mc = rw.random_walk_rms_curves("mc", [0.01, 0.02, 0.03, 0.04], seed=0)
    assert td.shape == (3, 101) and mc.shape == (4, 101)
    initial = np.sqrt(np.mean((0.5 - np.arange(1, 6) / 6) ** 2))
    np.testing.assert_allclose(td[:, 0], initial)
    assert td[:, -1].min() < 0.7 * mc[:, -1].min()
    assert 0.02 < td[0, -1] < 0.07
    assert 0.06 < mc[:, -1].min() < 0.13
    # Larger α learns faster at first: after 10 episodes α = 0.15 is ahead of α = 0.05.
    assert td[2, 10] < td[0, 10]


def test_example_6_2_left_panel_values_approach_truth() -> None:
    # Example 6.2 (left): after 100 episodes with α = 0.1, TD(0) values are close to 1/6..5/6.
    episodes = rw.random_walk_episodes(100, seed=1)
    v0 = np.array([0, 0.5, 0.5, 0.5, 0.5, 0.5, 0])
    V = P.td0_prediction(episodes, 7, alpha=0.1, initial_value=v0)
    assert P.rms_error(V, RandomWalk().true_values(), np.arange(1, 6)) < 0.12
    assert V[0] == V[6] == 0.0


def test_rms_error() -> None:
    assert P.rms_error([1.0, 2.0, 3.0], [1.0, 2.0, 7.0], [1, 2]) == pytest.approx(np.sqrt(8))
    np.testing.assert_allclose(
        P.rms_error(np.zeros((2, 3)), [3.0, 0.0, 4.0]), [np.sqrt(25 / 3)] * 2
    )


# ------------------------------------------------------------------ n-step TD, Figure 7.2


def test_n_step_td_limits() -> None:
    episodes = rw.random_walk_episodes(30, n_states=19, seed=2)
    kw = dict(alpha=0.2, gamma=0.9, initial_value=0.1)
    # n = 1 is TD(0); n longer than every episode is constant-α every-visit MC (§7.1).
    np.testing.assert_allclose(
        P.n_step_td(episodes, 21, n=1, **kw), P.td0_prediction(episodes, 21, **kw), atol=1e-12
    )
    np.testing.assert_allclose(
        P.n_step_td(episodes, 21, n=10_000, **kw),
        P.mc_prediction(episodes, 21, gamma=0.9, first_visit=False, alpha=0.2, initial_value=0.1),
        atol=1e-12,
    )
    with pytest.raises(ValueError):
        P.n_step_td(episodes, 21, n=0, alpha=0.1)


def test_n_step_td_by_hand() -> None:
    # n = 2, γ = 1: G_{0:2} = R1 + R2 + V(S2); G_{1:3} = R2 + R3 (terminal).
    V = P.n_step_td(
        [([0, 1, 2, 3], [1.0, 2.0, 3.0])], 4, n=2, alpha=1.0, initial_value=[0.0, 0.0, 10.0, 0.0]
    )
    np.testing.assert_allclose(V, [13.0, 5.0, 3.0, 0.0])
    # Truncated after one step: bootstrap from the final state with γ^1.
    V = P.n_step_td(
        [([0, 1], [1.0], False)], 2, n=3, alpha=1.0, gamma=0.5, initial_value=[0.0, 4.0]
    )
    assert V[0] == pytest.approx(3.0)


@pytest.mark.parametrize("n", [1, 3, 1000])
def test_vectorised_n_step_engine_matches_reference(n: int) -> None:
    runs = walk_runs(3, 6, 7, seed=n)
    runs[1][2] = (runs[1][2][0][:4], runs[1][2][1][:3], False)  # a truncated episode
    alphas = [0.1, 0.4]
    v0 = np.linspace(-0.3, 0.3, 9)
    V = engine("n_step", runs, alphas, v0, n=n, gamma=0.9)
    for r, episodes in enumerate(runs):
        for i, alpha in enumerate(alphas):
            ref = P.n_step_td(episodes, 9, n=n, alpha=alpha, gamma=0.9, initial_value=v0)
            np.testing.assert_allclose(V[r, i], ref, atol=1e-12)


def test_figure_7_2_intermediate_n_is_best() -> None:
    # Figure 7.2: RMS error over 19 states and the first 10 episodes, 100 runs. The book's
    # best is n = 4 near α = 0.4 with error ≈ 0.25; n = 1 and large n are worse.
    # Measured (seed 0): best n = 4 at α = 0.4, 0.264; best per n (1, 2, 4, 8, 16):
    # 0.347, 0.280, 0.264, 0.279, 0.321.
    ns = [1, 2, 4, 8, 16]
    errors = rw.n_step_experiment(ns, ALPHAS, n_runs=100, seed=0)
    assert errors.shape == (5, 10)
    best_n, best_alpha = np.unravel_index(np.argmin(errors), errors.shape)
    assert ns[best_n] in (2, 4, 8)
    assert 0.2 < errors.min() < 0.3
    per_n = errors.min(axis=1)
    assert per_n[0] > per_n.min() + 0.05 and per_n[-1] > per_n.min() + 0.03
    assert 0.2 <= ALPHAS[best_alpha] <= 0.7


# ------------------------------------------------------------------ λ-returns and traces


def test_lambda_returns_limits() -> None:
    rng = np.random.default_rng(0)
    rewards, v_next = rng.normal(size=6), rng.normal(size=6)
    # λ = 0: the one-step TD targets; λ = 1: the Monte Carlo returns (§12.1).
    td_targets = rewards + 0.9 * np.append(v_next[:-1], 0.0)
    np.testing.assert_allclose(P.lambda_returns(rewards, v_next, 0.9, 0.0), td_targets)
    np.testing.assert_allclose(
        P.lambda_returns(rewards, v_next, 0.9, 1.0), P.returns_to_go(rewards, 0.9)
    )
    np.testing.assert_allclose(
        P.lambda_returns(rewards, v_next, 0.9, 1.0, terminated=False),
        P.returns_to_go(rewards, 0.9, bootstrap=v_next[-1]),
    )


def test_lambda_return_is_weighted_average_of_n_step_returns() -> None:
    # Eq. 12.3 for an episode ending at T:
    # G^λ_t = (1-λ) Σ_{n=1}^{T-t-1} λ^{n-1} G_{t:t+n} + λ^{T-t-1} G_t.
    rng = np.random.default_rng(1)
    T, gamma, lam = 7, 0.8, 0.6
    rewards, v_next = rng.normal(size=T), rng.normal(size=T)
    v_next[-1] = 0.0
    G_lam = P.lambda_returns(rewards, v_next, gamma, lam)
    for t in range(T):

        def n_step(n: int, t: int = t) -> float:
            g = sum(gamma**i * rewards[t + i] for i in range(n))
            return g + (gamma**n * v_next[t + n - 1] if t + n < T else 0.0)

        expected = (1 - lam) * sum(lam ** (n - 1) * n_step(n) for n in range(1, T - t))
        expected += lam ** (T - t - 1) * n_step(T - t)
        assert G_lam[t] == pytest.approx(expected)


def test_offline_lambda_return_limits() -> None:
    episodes = rw.random_walk_episodes(20, n_states=19, seed=4)
    kw = dict(alpha=0.1, gamma=1.0, initial_value=0.0)
    # λ = 1 is constant-α every-visit MC.
    np.testing.assert_allclose(
        P.offline_lambda_return(episodes, 21, lam=1.0, **kw),
        P.mc_prediction(episodes, 21, first_visit=False, alpha=0.1),
        atol=1e-12,
    )
    # λ = 0 moves every visited state toward its TD(0) target R + γ V(S'), with the values
    # frozen during the episode (offline).
    states, rewards = episodes[0]
    V0 = np.linspace(-1, 1, 21)
    targets = rewards + np.append(V0[states[1:-1]], 0.0)
    V = V0.copy()
    for s, g in zip(states[:-1], targets, strict=True):
        V[s] += 0.1 * (g - V[s])
    np.testing.assert_allclose(
        P.offline_lambda_return([episodes[0]], 21, lam=0.0, alpha=0.1, initial_value=V0), V
    )


def test_trace_updates() -> None:
    # Eq. 12.5 (accumulating), §12.5 replacing, eq. 12.11 (dutch), γλ = 0.5.
    e = P.accumulating_trace_update(np.array([0.5, 0.0, 1.0]), 0, 1.0, 0.5)
    np.testing.assert_allclose(e, [1.25, 0.0, 0.5])
    e = P.replacing_trace_update(np.array([0.5, 0.0, 1.0]), 0, 1.0, 0.5)
    np.testing.assert_allclose(e, [1.0, 0.0, 0.5])
    e = P.dutch_trace_update(np.array([0.5, 0.0, 1.0]), 0, 1.0, 0.5, 0.2)
    np.testing.assert_allclose(e, [(1 - 0.2) * 0.5 * 0.5 + 1.0, 0.0, 0.5])
    e = np.zeros(3)
    assert P.accumulating_trace_update(e, 1, 0.9, 0.8) is e  # in place


@pytest.mark.parametrize("trace", ["accumulating", "replacing", "dutch"])
def test_td_lambda_with_lambda_zero_is_td0(trace: str) -> None:
    episodes = rw.random_walk_episodes(20, seed=5)
    kw = dict(alpha=0.3, gamma=0.9, initial_value=0.5)
    np.testing.assert_allclose(
        P.td_lambda(episodes, 7, lam=0.0, trace=trace, **kw),
        P.td0_prediction(episodes, 7, **kw),
        atol=1e-12,
    )
    np.testing.assert_allclose(
        P.true_online_td_lambda(episodes, 7, lam=0.0, **kw),
        P.td0_prediction(episodes, 7, **kw),
        atol=1e-12,
    )
    with pytest.raises(ValueError, match="trace"):
        P.td_lambda(episodes, 7, lam=0.5, alpha=0.1, trace="nope")


def test_td_lambda_by_hand() -> None:
    # Two steps, γ = 1, λ = 0.5, α = 1, V = 0: δ_0 = 0, then δ_1 = 1 updates S_1 by 1 and S_0
    # by γλ = 0.5 through the accumulating trace.
    V = P.td_lambda([([0, 1, 2], [0.0, 1.0])], 3, lam=0.5, alpha=1.0)
    np.testing.assert_allclose(V, [0.5, 1.0, 0.0])


def test_true_online_matches_small_step_offline_lambda_return() -> None:
    # For small α the online methods approach the offline λ-return algorithm (§12.2, §12.5).
    episodes = rw.random_walk_episodes(5, n_states=19, seed=6)
    kw = dict(lam=0.8, alpha=0.01)
    offline = P.offline_lambda_return(episodes, 21, **kw)
    for online in (P.true_online_td_lambda(episodes, 21, **kw), P.td_lambda(episodes, 21, **kw)):
        assert np.max(np.abs(online - offline)) < 0.1 * np.max(np.abs(offline))


@pytest.mark.parametrize("method", rw.LAMBDA_METHODS)
def test_vectorised_lambda_engine_matches_reference(method: str) -> None:
    runs = walk_runs(3, 5, 7, seed=11)
    runs[2][1] = (runs[2][1][0][:3], runs[2][1][1][:2], False)  # a truncated episode
    alphas = [0.05, 0.3]
    v0 = np.linspace(-0.2, 0.4, 9)
    V = engine(method, runs, alphas, v0, lam=0.7, gamma=0.95)
    for r, episodes in enumerate(runs):
        for i, alpha in enumerate(alphas):
            kw = dict(lam=0.7, alpha=alpha, gamma=0.95, initial_value=v0)
            if method == "offline_lambda_return":
                ref = P.offline_lambda_return(episodes, 9, **kw)
            elif method == "true_online":
                ref = P.true_online_td_lambda(episodes, 9, **kw)
            else:
                ref = P.td_lambda(episodes, 9, trace=method, **kw)
            np.testing.assert_allclose(V[r, i], ref, atol=1e-12)


@pytest.mark.parametrize("method", rw.LAMBDA_METHODS)
def test_vectorised_engine_runs_every_lambda_at_once(method: str) -> None:
    # An array of λ adds an axis and changes no number: each λ as if run alone.
    runs = walk_runs(4, 3, 7, seed=12)
    walks, alphas, v0 = Walks.from_episodes(runs), np.array([0.1, 0.6]), np.zeros(9)
    v_true, states = np.linspace(0.0, 1.0, 9), np.arange(1, 8)
    lams = np.array([0.0, 0.5, 0.9])
    V, rms = run_batched(method, walks, alphas, v0, lam=lams, v_true=v_true, rms_states=states)
    assert V.shape == (4, 3, 2, 9) and rms.shape == (4, 3, 2, 3)
    for i, lam in enumerate(lams):
        V1, rms1 = run_batched(
            method, walks, alphas, v0, lam=float(lam), v_true=v_true, rms_states=states
        )
        np.testing.assert_array_equal(V[:, i], V1)
        np.testing.assert_array_equal(rms[:, i], rms1)


def test_figure_12_3_offline_lambda_return() -> None:
    # Figure 12.3: offline λ-return on the 19-state walk, first 10 episodes, 100 runs. The
    # book's best λ is around 0.8-0.9 with error ≈ 0.25-0.27. Measured (seed 0): best λ = 0.8
    # at α = 0.4 with 0.263; λ = 0 (0.366) and λ = 1 (0.561) are clearly worse.
    lams = [0.0, 0.4, 0.8, 0.9, 0.95, 1.0]
    errors = rw.lambda_experiment(lams, ALPHAS, n_runs=100, seed=0)
    assert errors.shape == (6, 10)
    best_lam, _ = np.unravel_index(np.argmin(errors), errors.shape)
    assert lams[best_lam] in (0.8, 0.9)
    assert 0.22 < errors.min() < 0.3
    assert errors[0].min() > errors.min() + 0.05 and errors[-1].min() > errors.min() + 0.2


def test_figure_12_6_accumulating_traces_diverge_at_large_alpha() -> None:
    # Figure 12.6: TD(λ) with accumulating traces does about as well as the λ-return at its
    # best (measured: λ = 0.8, α = 0.3, 0.264) but blows up for large α with λ near 1 — it
    # reports nan or huge errors without warnings.
    errors = rw.lambda_experiment(
        [0.8, 0.99], [0.3, 1.0], method="accumulating", n_runs=50, seed=0
    )
    assert 0.22 < errors[0, 0] < 0.3
    assert not errors[1, 1] < 1.0  # nan or > 1
    with pytest.raises(ValueError, match="unknown method"):
        rw.lambda_experiment([0.5], [0.1], method="nope")


def test_prediction_algorithms_import_no_environment() -> None:
    # The algorithms learn from episodes; only the experiments and their engine know the
    # random walk (and they import the algorithms, not the other way round).
    import ast
    from pathlib import Path

    package = Path(P.__file__).parent
    for path in sorted(package.glob("*.py")):
        tree = ast.parse(path.read_text())
        modules = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        modules += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        knows_the_walk = ("rlcourse.envs", "gymnasium", "rlcourse.random_walk_")
        bad = [m for m in modules if m.startswith(knows_the_walk)]
        assert not bad, f"{path.name} imports {bad}"
