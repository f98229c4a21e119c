"""Known-wrong answers to ex05-td-control."""

from tests.known_wrong import Wrong

ASSIGNMENT = "ex05-td-control"

CASES = [
    Wrong(
        "sarsa-bootstraps-terminal",
        "sarsa_target",
        "def sarsa_target(r, q_next, a_next, gamma, terminated):\n"
        "    return float(r + gamma * q_next[a_next])\n",
        ("test_sarsa_target",),
        "bootstraps from Q(S', A') even when S' is terminal",
    ),
    Wrong(
        "sarsa-uses-max",
        "sarsa_target",
        "def sarsa_target(r, q_next, a_next, gamma, terminated):\n"
        "    if terminated:\n"
        "        return float(r)\n"
        "    return float(r + gamma * np.max(q_next))\n",
        ("test_sarsa_target",),
        "uses the max over next actions: that is the Q-learning target, not SARSA's",
    ),
    Wrong(
        "q-learning-max-over-states",
        "q_learning_target",
        "def q_learning_target(r, q_next, gamma, terminated):\n"
        "    r = np.asarray(r, dtype=float)\n"
        "    best = np.max(np.asarray(q_next, dtype=float), axis=0)\n"
        "    return np.where(terminated, r, r + gamma * best)\n",
        ("test_q_learning_target",),
        "takes the max over axis 0 (the transitions/states) instead of over the actions",
    ),
    Wrong(
        "q-learning-no-gamma",
        "q_learning_target",
        "def q_learning_target(r, q_next, gamma, terminated):\n"
        "    r = np.asarray(r, dtype=float)\n"
        "    return np.where(terminated, r, r + np.max(q_next, axis=-1))\n",
        ("test_q_learning_target",),
        "forgets to discount the bootstrapped value by gamma",
    ),
    Wrong(
        "q-learning-bootstraps-terminal",
        "q_learning_target",
        "def q_learning_target(r, q_next, gamma, terminated):\n"
        "    return np.asarray(r, dtype=float) + gamma * np.max(q_next, axis=-1)\n",
        ("test_q_learning_target",),
        "bootstraps from the terminal state's stored action values",
    ),
    Wrong(
        "expected-sarsa-uniform",
        "expected_sarsa_target",
        "def expected_sarsa_target(r, q_next, epsilon, gamma, terminated):\n"
        "    r = np.asarray(r, dtype=float)\n"
        "    expected = np.mean(np.asarray(q_next, dtype=float), axis=-1)\n"
        "    return np.where(terminated, r, r + gamma * expected)\n",
        ("test_expected_sarsa_target",),
        "averages the next action values uniformly, ignoring the epsilon-greedy probabilities",
    ),
    Wrong(
        "expected-sarsa-ties-full-mass",
        "expected_sarsa_target",
        "def expected_sarsa_target(r, q_next, epsilon, gamma, terminated):\n"
        "    r = np.asarray(r, dtype=float)\n"
        "    q_next = np.asarray(q_next, dtype=float)\n"
        "    greedy = q_next == q_next.max(axis=-1, keepdims=True)\n"
        "    probs = epsilon / q_next.shape[-1] + (1.0 - epsilon) * greedy\n"
        "    return np.where(terminated, r, r + gamma * np.sum(probs * q_next, axis=-1))\n",
        ("test_expected_sarsa_target",),
        "gives every tied greedy action the whole 1 - epsilon: probabilities sum to more than 1",
    ),
    Wrong(
        "expected-sarsa-epsilon-on-others-only",
        "expected_sarsa_target",
        "def expected_sarsa_target(r, q_next, epsilon, gamma, terminated):\n"
        "    r = np.asarray(r, dtype=float)\n"
        "    q_next = np.asarray(q_next, dtype=float)\n"
        "    n = q_next.shape[-1]\n"
        "    greedy = q_next == q_next.max(axis=-1, keepdims=True)\n"
        "    probs = np.where(greedy, (1.0 - epsilon) / greedy.sum(axis=-1, keepdims=True),\n"
        "                     epsilon / (n - 1))\n"
        "    return np.where(terminated, r, r + gamma * np.sum(probs * q_next, axis=-1))\n",
        ("test_expected_sarsa_target",),
        "spreads epsilon over the non-greedy actions only (greedy actions get 1 - epsilon, "
        "not 1 - epsilon + epsilon/|A|)",
    ),
    Wrong(
        "step-truncated-as-terminated",
        "q_learning_step",
        "def q_learning_step(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):\n"
        "    Q = np.array(Q, dtype=float)\n"
        "    done = terminated or truncated\n"
        "    target = r if done else r + gamma * np.max(Q[s_next])\n"
        "    Q[s, a] += alpha * (target - Q[s, a])\n"
        "    return Q\n",
        ("test_q_learning_step",),
        "treats a time-out like termination: no bootstrap on truncated steps",
    ),
    Wrong(
        "step-bootstraps-terminal",
        "q_learning_step",
        "def q_learning_step(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):\n"
        "    Q = np.array(Q, dtype=float)\n"
        "    Q[s, a] += alpha * (r + gamma * np.max(Q[s_next]) - Q[s, a])\n"
        "    return Q\n",
        ("test_q_learning_step",),
        "bootstraps from the terminal state's action values",
    ),
    Wrong(
        "step-max-over-states",
        "q_learning_step",
        "def q_learning_step(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):\n"
        "    Q = np.array(Q, dtype=float)\n"
        "    target = r if terminated else r + gamma * np.max(Q[:, a])\n"
        "    Q[s, a] += alpha * (target - Q[s, a])\n"
        "    return Q\n",
        ("test_q_learning_step",),
        "takes the max over the states (a column of Q) instead of over the next state's actions",
    ),
    Wrong(
        "step-no-gamma",
        "q_learning_step",
        "def q_learning_step(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):\n"
        "    Q = np.array(Q, dtype=float)\n"
        "    target = r if terminated else r + np.max(Q[s_next])\n"
        "    Q[s, a] += alpha * (target - Q[s, a])\n"
        "    return Q\n",
        ("test_q_learning_step",),
        "forgets gamma in the bootstrapped target",
    ),
    Wrong(
        "watkins-never-cut",
        "watkins_trace_cut",
        "def watkins_trace_cut(e, a, greedy_a, gamma, lam):\n"
        "    return gamma * lam * np.asarray(e, dtype=float)\n",
        ("test_watkins_trace_cut",),
        "decays the traces after exploratory actions too (that is SARSA(lambda)'s trace)",
    ),
    Wrong(
        "watkins-lambda-only",
        "watkins_trace_cut",
        "def watkins_trace_cut(e, a, greedy_a, gamma, lam):\n"
        "    e = np.asarray(e, dtype=float)\n"
        "    return lam * e if a == greedy_a else np.zeros_like(e)\n",
        ("test_watkins_trace_cut",),
        "decays the traces by lambda only, forgetting gamma",
    ),
]
