"""Known-wrong answers to ex09-actor-critic."""

from tests.known_wrong import Wrong

ASSIGNMENT = "ex09-actor-critic"

_GAE_HEAD = "def gae(rewards, values, next_values, terminated, truncated, gamma, lam):\n"

CASES = [
    Wrong(
        "td-bootstraps-terminal",
        "td_advantage",
        "def td_advantage(rewards, values, next_values, terminated, gamma):\n"
        "    return (np.asarray(rewards, dtype=float) + gamma * np.asarray(next_values)\n"
        "            - np.asarray(values))\n",
        ("test_td_advantage",),
        "bootstraps from V(s') even when s' is terminal",
    ),
    Wrong(
        "td-no-baseline",
        "td_advantage",
        "def td_advantage(rewards, values, next_values, terminated, gamma):\n"
        "    alive = 1.0 - np.asarray(terminated, dtype=float)\n"
        "    return np.asarray(rewards, dtype=float) + gamma * alive * np.asarray(next_values)\n",
        ("test_td_advantage",),
        "returns the TD target, forgetting to subtract V(s)",
    ),
    Wrong(
        "gae-no-done-mask",
        "gae",
        _GAE_HEAD + "    delta = td_advantage(rewards, values, next_values, terminated, gamma)\n"
        "    adv = np.zeros_like(delta)\n"
        "    running = np.zeros_like(delta[0])\n"
        "    for t in range(len(delta) - 1, -1, -1):\n"
        "        running = delta[t] + gamma * lam * running\n"
        "        adv[t] = running\n"
        "    return adv\n",
        ("test_gae",),
        "GAE without the done mask: the sum runs on into the next episode",
    ),
    Wrong(
        "gae-truncation-as-termination",
        "gae",
        _GAE_HEAD + "    ended = np.logical_or(terminated, truncated)\n"
        "    delta = td_advantage(rewards, values, next_values, ended, gamma)\n"
        "    adv = np.zeros_like(delta)\n"
        "    running = np.zeros_like(delta[0])\n"
        "    for t in range(len(delta) - 1, -1, -1):\n"
        "        running = delta[t] + gamma * lam * (1.0 - ended[t]) * running\n"
        "        adv[t] = running\n"
        "    return adv\n",
        ("test_gae",),
        "treats a time-out like termination: no bootstrap from V(s') at truncation",
    ),
    Wrong(
        "gae-only-terminated-stops",
        "gae",
        _GAE_HEAD + "    delta = td_advantage(rewards, values, next_values, terminated, gamma)\n"
        "    adv = np.zeros_like(delta)\n"
        "    running = np.zeros_like(delta[0])\n"
        "    for t in range(len(delta) - 1, -1, -1):\n"
        "        running = delta[t] + gamma * lam * (1.0 - terminated[t]) * running\n"
        "        adv[t] = running\n"
        "    return adv\n",
        ("test_gae",),
        "stops the sum at termination only: a truncated episode leaks into the next one",
    ),
    Wrong(
        "gae-forward-sum",
        "gae",
        _GAE_HEAD + "    delta = td_advantage(rewards, values, next_values, terminated, gamma)\n"
        "    carry = gamma * lam * (1.0 - np.logical_or(terminated, truncated))\n"
        "    adv = np.zeros_like(delta)\n"
        "    running = np.zeros_like(delta[0])\n"
        "    for t in range(len(delta)):\n"
        "        running = delta[t] + (carry[t - 1] if t else 0.0) * running\n"
        "        adv[t] = running\n"
        "    return adv\n",
        ("test_gae",),
        "sums the TD errors forward in time (over the past) instead of over the future",
    ),
    Wrong(
        "huber-is-mse",
        "huber",
        "def huber(pred, target, delta=1.0):\n"
        "    diff = np.asarray(pred, dtype=float) - np.asarray(target, dtype=float)\n"
        "    return float(np.mean(0.5 * diff**2)), diff / diff.size\n",
        ("test_huber",),
        "half the squared error everywhere: no linear part, unbounded gradient",
    ),
    Wrong(
        "huber-grad-sign",
        "huber",
        "def huber(pred, target, delta=1.0):\n"
        "    diff = np.asarray(target, dtype=float) - np.asarray(pred, dtype=float)\n"
        "    small = np.abs(diff) <= delta\n"
        "    per = np.where(small, 0.5 * diff**2, delta * (np.abs(diff) - 0.5 * delta))\n"
        "    return float(per.mean()), np.clip(diff, -delta, delta) / diff.size\n",
        ("test_huber",),
        "the gradient is taken with respect to the target (a sign flip)",
    ),
    Wrong(
        "ppo-sign-flip",
        "ppo_clip_loss",
        "def ppo_clip_loss(log_prob, old_log_prob, advantages, clip):\n"
        "    ratio = np.exp(np.asarray(log_prob) - np.asarray(old_log_prob))\n"
        "    unclipped = ratio * advantages\n"
        "    clipped = np.clip(ratio, 1.0 - clip, 1.0 + clip) * advantages\n"
        "    active = unclipped <= clipped\n"
        "    return (float(-np.mean(np.minimum(unclipped, clipped))),\n"
        "            (unclipped * active) / len(ratio))\n",
        ("test_ppo_clip_loss", "test_make_agent"),
        "a sign flip: the gradient of the objective returned with the loss, so descent "
        "makes good actions less likely",
    ),
    Wrong(
        "ppo-clip-wrong-side",
        "ppo_clip_loss",
        "def ppo_clip_loss(log_prob, old_log_prob, advantages, clip):\n"
        "    ratio = np.exp(np.asarray(log_prob) - np.asarray(old_log_prob))\n"
        "    unclipped = ratio * advantages\n"
        "    clipped = np.clip(ratio, 1.0 - clip, 1.0 + clip) * advantages\n"
        "    active = unclipped >= clipped\n"
        "    return (float(-np.mean(np.maximum(unclipped, clipped))),\n"
        "            -(unclipped * active) / len(ratio))\n",
        ("test_ppo_clip_loss",),
        "the ratio clipped on the wrong side: max instead of min, so the gradient is cut where "
        "it should stay and kept where the objective should be flat",
    ),
    Wrong(
        "ppo-objective-not-loss",
        "ppo_clip_loss",
        "def ppo_clip_loss(log_prob, old_log_prob, advantages, clip):\n"
        "    ratio = np.exp(np.asarray(log_prob) - np.asarray(old_log_prob))\n"
        "    unclipped = ratio * advantages\n"
        "    clipped = np.clip(ratio, 1.0 - clip, 1.0 + clip) * advantages\n"
        "    active = unclipped <= clipped\n"
        "    return float(np.mean(np.minimum(unclipped, clipped))), "
        "(unclipped * active) / len(ratio)\n",
        ("test_ppo_clip_loss",),
        "returns the objective and its gradient, not the loss to minimise",
    ),
    Wrong(
        "agent-ignores-budget",
        "make_agent",
        "def make_agent(seed, total_steps):\n"
        "    return train('CartPole-v1', total_steps=2_000, seed=seed, progress=False,\n"
        "                 advantage_fn=gae, surrogate_fn=ppo_clip_loss)\n",
        ("test_make_agent",),
        "ignores the step budget: 2 000 steps do not balance the pole",
    ),
]
