"""rlcourse.figures.policy_gradient: the continuous CartPole is CartPole with a scaled force,
the PPO panel is Schulman et al.'s Figure 1, the variance measurement ranks the reductions."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv  # noqa: E402

from rlcourse import policy_gradient as pg  # noqa: E402
from rlcourse.figures import policy_gradient as pgfig  # noqa: E402

pytestmark = pytest.mark.filterwarnings("error")


def test_continuous_cartpole_at_full_force_is_cartpole() -> None:
    cont = pgfig.ContinuousCartPoleVector(4)
    ref = CartPoleVectorEnv(num_envs=4, max_episode_steps=500)
    a, _ = cont.reset(seed=3)
    b, _ = ref.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(30):
        push = rng.integers(2, size=4)
        a, ra, ta, _, _ = cont.step(np.where(push == 1, 1.0, -1.0)[:, None])
        b, rb, tb, _, _ = ref.step(push)
        np.testing.assert_allclose(a, b)
        np.testing.assert_array_equal(ta, tb)


def test_continuous_cartpole_half_force() -> None:
    # a = 0.5 pushes right with 5 N: CartPole's own dynamics with force_mag = 5.
    cont = pgfig.ContinuousCartPole()
    ref = gym.make("CartPole-v1")
    a, _ = cont.reset(seed=1)
    b, _ = ref.reset(seed=1)
    ref.unwrapped.force_mag = 5.0
    for _ in range(5):
        a, *_ = cont.step(np.array([0.5], np.float32))
        b, *_ = ref.step(1)
    np.testing.assert_allclose(a, b)
    assert cont.action_space.shape == (1,)


def test_ppo_panel_is_the_clipped_objective() -> None:
    # Schulman et al. (2017), Figure 1: for A > 0 flat at 1 + eps beyond rho = 1 + eps, for
    # A < 0 flat at -(1 - eps) below rho = 1 - eps; the unclipped line elsewhere.
    fig = pgfig.plot_ppo_objective(epsilon=0.2)
    pos, neg = fig.axes
    rho, lpos = pos.lines[1].get_data()
    _, lneg = neg.lines[1].get_data()
    np.testing.assert_allclose(lpos[rho >= 1.2], 1.2)
    np.testing.assert_allclose(lpos[rho <= 1.2], rho[rho <= 1.2])
    np.testing.assert_allclose(lneg[rho <= 0.8], -0.8)
    np.testing.assert_allclose(lneg[rho >= 0.8], -rho[rho >= 0.8])


def test_gamma_figure_draws_the_credit_horizon() -> None:
    h = pg.History(episode_returns=[10.0] * 30, episode_lengths=[10] * 30, steps=300)
    fig = pgfig.gamma_figure(0.9, {0.9: [h], 1.0: [h]})
    chosen = [ln for ln in fig.axes[0].lines if ln.get_color() == "C3"][0]
    t, w = chosen.get_data()
    # G_t of 500 rewards of 1 is (1 - gamma^(500 - t)) / (1 - gamma), normalised by G_0.
    g = (1 - 0.9 ** (500 - t)) / (1 - 0.9)
    np.testing.assert_allclose(w, g / g.max())
    assert "horizon 1/(1-γ) = 10" in fig.axes[0].get_title()


def _fake_gamma_runs() -> dict[float, list[pg.History]]:
    # Different curves for each discount (two runs for one of them), so that a run drawn in
    # the colour of another discount changes the picture; training would take seconds.
    rng = np.random.default_rng(0)
    lengths = dict(zip(pgfig.GAMMAS, ([40], [35, 33], [30], [25]), strict=True))
    return {
        g: [
            pg.History(
                episode_returns=list(rng.uniform(10, 500, size=n)),
                episode_lengths=list(rng.integers(10, 500, size=n)),
            )
            for n in ns
        ]
        for g, ns in lengths.items()
    }


def test_gamma_slider_redrawn_in_place_matches_new_figures() -> None:
    # The live slider keeps one figure and calls its update hook (rlcourse.widgets.LiveFigure):
    # each picture must be the one a new figure with the same layout gives, back and forth.
    import functools
    import io

    import matplotlib.pyplot as plt

    from rlcourse.widgets import FrozenLayout, LiveFigure, render_png

    fn = functools.partial(pgfig.gamma_figure, data=_fake_gamma_runs())
    live, layout = LiveFigure(fn), FrozenLayout()
    gammas = list(pgfig.GAMMAS)
    for gamma in [gammas[2], gammas[0], gammas[-1], gammas[1], gammas[2]]:
        kept = plt.imread(io.BytesIO(live.png({"gamma": gamma})), format="png")
        new = plt.imread(io.BytesIO(render_png(fn, {"gamma": gamma}, layout=layout)), format="png")
        np.testing.assert_array_equal(kept, new)
    assert live.figure is not None, "gamma_figure has an update hook"


def test_reward_to_go_and_baselines_reduce_the_variance() -> None:
    out = pgfig.gradient_variance(60, pretrain_steps=1000)
    var = {k: v["variance"] for k, v in out["results"].items()}
    assert var["reward to go"] < var["whole return"]
    assert var["+ mean baseline"] < var["+ discount 0.99"] < var["reward to go"]
    assert out["results"]["whole return"]["cosine"] == pytest.approx(1.0)


def test_gradient_variance_is_the_same_on_every_run() -> None:
    # Every episode is drawn from seeded resets: an unseeded one once made the ordering
    # above hold on some runs only.
    first = pgfig.gradient_variance(12, pretrain_steps=300, seed=3)
    assert pgfig.gradient_variance(12, pretrain_steps=300, seed=3) == first
