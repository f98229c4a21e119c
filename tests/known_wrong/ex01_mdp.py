"""Known-wrong answers to ex01-mdp."""

from tests.known_wrong import Wrong

ASSIGNMENT = "ex01-mdp"

CASES = [
    Wrong(
        "no-discount",
        "discounted_return",
        "def discounted_return(rewards, gamma):\n    return float(np.sum(rewards))\n",
        ("test_discounted_return",),
        "forgets gamma: sums the rewards",
    ),
    Wrong(
        "discount-off-by-one",
        "discounted_return",
        "def discounted_return(rewards, gamma):\n"
        "    rewards = np.asarray(rewards, dtype=float)\n"
        "    return float(np.sum(rewards * gamma ** np.arange(1, len(rewards) + 1)))\n",
        ("test_discounted_return",),
        "discounts the first reward too (gamma**(k+1))",
    ),
    Wrong(
        "transposed-P",
        "recycling_robot",
        "def recycling_robot(alpha, beta, r_search, r_wait, r_rescue):\n"
        "    P = np.zeros((2, 2, 2)); R = np.zeros((2, 2))\n"
        "    P[HIGH, SEARCH, HIGH] = alpha; P[LOW, SEARCH, HIGH] = 1 - alpha\n"
        "    P[LOW, SEARCH, LOW] = beta; P[HIGH, SEARCH, LOW] = 1 - beta\n"
        "    P[HIGH, WAIT, HIGH] = P[LOW, WAIT, LOW] = 1.0\n"
        "    R[:, SEARCH] = r_search; R[LOW, SEARCH] = beta * r_search + (1 - beta) * r_rescue\n"
        "    R[:, WAIT] = r_wait\n"
        "    return P, R\n",
        ("test_recycling_robot",),
        "indexes P as [s', a, s]",
    ),
    Wrong(
        "reward-not-expected",
        "recycling_robot",
        "def recycling_robot(alpha, beta, r_search, r_wait, r_rescue):\n"
        "    P = np.zeros((2, 2, 2)); R = np.zeros((2, 2))\n"
        "    P[HIGH, SEARCH] = [alpha, 1 - alpha]; P[LOW, SEARCH] = [1 - beta, beta]\n"
        "    P[HIGH, WAIT, HIGH] = P[LOW, WAIT, LOW] = 1.0\n"
        "    R[:, SEARCH] = r_search; R[:, WAIT] = r_wait\n"
        "    return P, R\n",
        ("test_recycling_robot",),
        "ignores the rescue penalty: R is not the expected reward",
    ),
    Wrong(
        "policy-not-normalised",
        "epsilon_soft_policy",
        "def epsilon_soft_policy(actions, n_actions, epsilon):\n"
        "    pi = np.full((len(actions), n_actions), epsilon / n_actions)\n"
        "    pi[np.arange(len(actions)), actions] = 1.0\n"
        "    return pi\n",
        ("test_epsilon_soft_policy",),
        "gives the preferred action probability 1 on top of epsilon/n: rows do not sum to 1",
    ),
    Wrong(
        "mc-undiscounted",
        "mc_value_estimate",
        "def mc_value_estimate(P, R, pi, gamma, start, n_episodes, horizon, rng):\n"
        "    n_states, n_actions = R.shape\n"
        "    total = 0.0\n"
        "    for _ in range(n_episodes):\n"
        "        s = start\n"
        "        for _ in range(horizon):\n"
        "            a = rng.choice(n_actions, p=pi[s])\n"
        "            total += R[s, a]\n"
        "            s = rng.choice(n_states, p=P[s, a])\n"
        "    return total / n_episodes\n",
        ("test_mc_value_estimate",),
        "forgets to discount the sampled rewards",
    ),
    Wrong(
        "mc-global-random",
        "mc_value_estimate",
        "def mc_value_estimate(P, R, pi, gamma, start, n_episodes, horizon, rng):\n"
        "    n_states, n_actions = R.shape\n"
        "    total = 0.0\n"
        "    for _ in range(n_episodes):\n"
        "        s, g, d = start, 0.0, 1.0\n"
        "        for _ in range(horizon):\n"
        "            a = np.random.choice(n_actions, p=pi[s])\n"
        "            g += d * R[s, a]; d *= gamma\n"
        "            s = np.random.choice(n_states, p=P[s, a])\n"
        "        total += g\n"
        "    return total / n_episodes\n",
        ("test_mc_value_estimate",),
        "uses the global np.random instead of rng: not reproducible",
    ),
]
