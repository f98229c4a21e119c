"""Figures of the MC-vs-TD chapter: right numbers, a Figure at every slider value."""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from rlcourse import prediction as pred  # noqa: E402
from rlcourse import random_walk_experiments as rw  # noqa: E402
from rlcourse.experiments import td as tdx  # noqa: E402
from rlcourse.figures import td as figs  # noqa: E402

pytestmark = pytest.mark.usefixtures("strict_figures")


@pytest.fixture(scope="module")
def small_study() -> tdx.LambdaStudy:
    return tdx.lambda_study(n_runs=5, seed=0)


def test_td_walk_snapshots_start_at_one_half_and_move_one_state_first() -> None:
    # Example 6.2 (left): V = 0.5 initially; after one episode only the state next to the exit
    # has moved, by alpha * 0.5 = 0.05 (to 0.45 for A, 0.55 for E).
    snaps = tdx.td_walk_snapshots((0, 1, 100), alpha=0.1, seed=0)
    np.testing.assert_array_equal(snaps[0], 0.5)
    changed = np.flatnonzero(snaps[1] != 0.5)
    assert len(changed) == 1 and changed[0] in (0, 4)
    assert snaps[1][changed[0]] == pytest.approx(0.45 if changed[0] == 0 else 0.55)
    # After 100 episodes the estimates are close to 1/6 .. 5/6 (seeded; error about 0.1).
    assert pred.rms_error(snaps[100], np.arange(1, 6) / 6) < 0.15


def test_td_walk_snapshots_equal_one_uninterrupted_run() -> None:
    snaps = tdx.td_walk_snapshots((3, 10), alpha=0.1, seed=7)
    episodes = rw.random_walk_episodes(10, n_states=5, seed=7)
    V0 = np.r_[0.0, np.full(5, 0.5), 0.0]
    V = pred.td0_prediction(episodes, 7, alpha=0.1, initial_value=V0)
    np.testing.assert_allclose(snaps[10], V[1:-1])


def test_td_walk_snapshots_rejects_decreasing_checkpoints() -> None:
    with pytest.raises(ValueError, match="increasing"):
        tdx.td_walk_snapshots((10, 1))


def test_plot_walk_values_draws_every_snapshot_and_the_truth() -> None:
    ax = figs.plot_walk_values(tdx.td_walk_snapshots((0, 1), seed=0), title="t")
    assert len(ax.get_lines()) == 3
    assert ax.get_title() == "t"


def test_plot_alpha_curves_with_gaps_and_highlight() -> None:
    errors = np.array([[0.5, 0.3, np.nan], [0.5, 0.4, 0.45]])
    ax = figs.plot_alpha_curves([0.0, 0.5, 1.0], errors, ["a", "b"], highlight=0)
    # Grey for the others, then the highlighted curve on top.
    assert [line.get_label() for line in ax.get_lines()][-1] == "a"
    ax.figure.savefig(io.BytesIO(), format="png")


def test_lambda_study_shapes_and_td0_rows(small_study: tdx.LambdaStudy) -> None:
    shape = (len(tdx.LAMBDAS), len(tdx.LAMBDA_ALPHAS))
    assert all(v.shape == shape for v in small_study.errors.values())
    # lambda = 0: both online traces are TD(0), the same as one-step TD on the same episodes.
    acc, rep = small_study.errors["accumulating"][0], small_study.errors["replacing"][0]
    np.testing.assert_allclose(acc, rep)
    n1 = rw.n_step_experiment([1], tdx.LAMBDA_ALPHAS, n_runs=5, seed=0)[0]
    np.testing.assert_allclose(acc, n1)
    # alpha = 0 never changes V = 0: the error is that of the initial values, sqrt(0.33).
    v = np.arange(-9, 10) / 10
    for errors in small_study.errors.values():
        assert errors[:, 0] == pytest.approx(np.sqrt(np.mean(v**2)))
    with pytest.raises(ValueError):
        small_study.errors["accumulating"][0, 0] = 1.0
    alpha, error = small_study.best("accumulating", 0.0)
    assert error == pytest.approx(np.nanmin(acc)) and alpha in tdx.LAMBDA_ALPHAS


def test_lambda_study_intermediate_lambda_is_best() -> None:
    # Figures 12.3 and 12.6: intermediate lambda (0.4 .. 0.9) beats both TD(0) and MC.
    study = tdx.lambda_study(n_runs=5, seed=0)
    for errors in study.errors.values():
        best = np.nanmin(errors, axis=1)
        assert tdx.LAMBDAS[int(np.argmin(best))] in (0.4, 0.8, 0.9)


@pytest.mark.parametrize("lam", [tdx.LAMBDAS[0], 0.9, tdx.LAMBDAS[-1]])
def test_lambda_figure_at_slider_values(lam: float, small_study: tdx.LambdaStudy) -> None:
    fig = figs.lambda_figure(lam, data=small_study)
    assert isinstance(fig, Figure)
    # The three error panels and the trace panel, whose text states 1/(1 - gamma * lambda).
    assert len(fig.axes) == len(tdx.LAMBDA_PANELS) + 1
    text = fig.axes[-1].texts[0].get_text()
    assert ("never decays" in text) if lam == 1.0 else (f"{1 / (1 - lam):.3g} steps" in text)
    fig.savefig(io.BytesIO(), format="png")


def test_lambda_figure_redrawn_in_place_matches_a_new_figure(
    small_study: tdx.LambdaStudy,
) -> None:
    # The live slider keeps one figure and calls its update hook (rlcourse.widgets.LiveFigure);
    # every picture must be the one a new figure with the same layout would give, including
    # lambda = 1 (no lifetime line) and the values whose best error is undefined.
    import functools

    from rlcourse.widgets import FrozenLayout, LiveFigure, render_png

    fn = functools.partial(figs.lambda_figure, data=small_study)
    live, layout = LiveFigure(fn), FrozenLayout()
    for lam in (0.8, tdx.LAMBDAS[0], tdx.LAMBDAS[-1], 0.9):
        kept = plt.imread(io.BytesIO(live.png({"lam": lam})), format="png")
        new = plt.imread(io.BytesIO(render_png(fn, {"lam": lam}, layout=layout)), format="png")
        np.testing.assert_array_equal(kept, new)
    assert live.figure is not None, "lambda_figure has an update hook"


def test_lambda_figure_rejects_unknown_lambda(small_study: tdx.LambdaStudy) -> None:
    with pytest.raises(ValueError, match="lam must be one of"):
        figs.lambda_figure(0.5, data=small_study)


def test_room_true_values_symmetric_and_zero_at_goal() -> None:
    v = tdx.room_true_values(5, gamma=0.9).reshape(5, 5)
    assert v[4, 4] == 0.0
    np.testing.assert_allclose(v, v.T, atol=1e-12)
    # The goal's neighbours are worth most; the far corner least.
    others = np.delete(v.ravel(), 24)
    assert v[3, 4] == pytest.approx(others.max()) and v[0, 0] == pytest.approx(others.min())
    assert others.min() > 0


def test_room_snapshots_spread_as_described() -> None:
    episodes = tdx.room_episodes(5, n_episodes=3, seed=1)
    snaps = tdx.room_snapshots(episodes, 25, (1, 3), gamma=0.9, alpha=0.3, lam=0.9)
    assert set(snaps) == {"TD(0)", "TD(λ=0.9)", "first-visit MC", "every-visit MC"}
    assert all(v.shape == (2, 25) for v in snaps.values())
    # One episode: TD(0) changes only the state that entered the goal, to alpha * 1.
    td = snaps["TD(0)"][0]
    last = int(episodes[0].observations[-2])
    assert np.flatnonzero(td).tolist() == [last] and td[last] == pytest.approx(0.3)
    # MC gives every visited state a return; later visits are closer to the reward, so the
    # every-visit average is at least the first-visit return.
    visited = np.unique(episodes[0].observations[:-1])
    assert np.flatnonzero(snaps["every-visit MC"][0]).tolist() == visited.tolist()
    assert np.all(snaps["every-visit MC"][0] >= snaps["first-visit MC"][0] - 1e-12)
    with pytest.raises(ValueError):
        tdx.room_snapshots(episodes, 25, (1, 5))


def test_plot_room_snapshots_returns_a_figure() -> None:
    episodes = tdx.room_episodes(4, n_episodes=2, seed=0)
    snaps = tdx.room_snapshots(episodes, 16, (1, 2), gamma=0.9)
    fig = figs.plot_room_snapshots(snaps, tdx.room_true_values(4, 0.9), (1, 2), (4, 4))
    assert isinstance(fig, Figure)
    # Four methods x (2 checkpoints + truth), plus the colorbar.
    assert len(fig.axes) == 4 * 3 + 1
    fig.savefig(io.BytesIO(), format="png")


def test_trace_lifetime_is_one_over_one_minus_gamma_lambda() -> None:
    # S&B §12.2: a trace decays by gamma * lambda per step, so its weights sum to
    # 1 / (1 - gamma * lambda): 10 steps at gamma = 1, lambda = 0.9; 1 step for TD(0).
    assert tdx.trace_lifetime(1.0, 0.9) == pytest.approx(10.0)
    assert tdx.trace_lifetime(0.95, 0.0) == 1.0
    assert tdx.trace_lifetime(1.0, 1.0) == float("inf")
    w = tdx.trace_weights(0.99, 0.9, 5000)
    assert w.sum() == pytest.approx(tdx.trace_lifetime(0.99, 0.9))
    # The same weights as the package's trace after one visit and k steps without one.
    z = np.zeros(3)
    pred.accumulating_trace_update(z, 1, 0.99, 0.9)
    for _ in range(4):
        z *= 0.99 * 0.9
    assert z[1] == pytest.approx(w[4])


def test_critic_regression_on_example_6_4() -> None:
    # S&B Example 6.4: batch MC gives V(A) = 0, batch TD V(A) = V(B) = 3/4. The MC regression
    # of V(S_t) on G_t is batch MC; the TD regression of V(S_t) - V(S_t+1) on R_t+1 gives TD's
    # answer here, because A's successor is always B.
    episodes = pred.example_6_4_episodes()
    fits = tdx.critic_regression(episodes, 3)
    np.testing.assert_allclose(fits.mc[:2], [0.0, 0.75], atol=1e-12)
    np.testing.assert_allclose(fits.td[:2], [0.75, 0.75], atol=1e-12)
    np.testing.assert_allclose(fits.mc[:2], pred.batch_mc(episodes, 3)[:2], atol=1e-12)
    np.testing.assert_allclose(fits.td[:2], pred.certainty_equivalence(episodes, 3)[:2], atol=1e-9)
    assert fits.n_pairs == 1 * 2 + 7
