"""Known-wrong answers to ex04-mc-td."""

from tests.known_wrong import Wrong

ASSIGNMENT = "ex04-mc-td"

_FV_HEAD = (
    "def first_visit_mc(episodes, n_states, gamma):\n"
    "    total = np.zeros(n_states)\n"
    "    count = np.zeros(n_states)\n"
    "    for states, rewards in episodes:\n"
)
_FV_TAIL = (
    "    V = np.zeros(n_states)\n"
    "    V[count > 0] = total[count > 0] / count[count > 0]\n"
    "    return V\n"
)

CASES = [
    Wrong(
        "every-visit",
        "first_visit_mc",
        _FV_HEAD + "        g = 0.0\n"
        "        for t in range(len(rewards) - 1, -1, -1):\n"
        "            g = rewards[t] + gamma * g\n"
        "            total[states[t]] += g\n"
        "            count[states[t]] += 1\n" + _FV_TAIL,
        ("test_first_visit_mc",),
        "averages the returns of every visit, not only the first visit in each episode",
    ),
    Wrong(
        "returns-undiscounted",
        "first_visit_mc",
        _FV_HEAD + "        seen = set()\n"
        "        for t in range(len(rewards)):\n"
        "            s = int(states[t])\n"
        "            if s not in seen:\n"
        "                seen.add(s)\n"
        "                total[s] += sum(rewards[t:])\n"
        "                count[s] += 1\n" + _FV_TAIL,
        ("test_first_visit_mc",),
        "computes each return forward as the plain sum of the later rewards, without gamma",
    ),
    Wrong(
        "discount-from-episode-start",
        "first_visit_mc",
        _FV_HEAD + "        seen = set()\n"
        "        for t in range(len(rewards)):\n"
        "            s = int(states[t])\n"
        "            if s not in seen:\n"
        "                seen.add(s)\n"
        "                T = len(rewards)\n"
        "                total[s] += sum(gamma ** k * rewards[k] for k in range(t, T))\n"
        "                count[s] += 1\n" + _FV_TAIL,
        ("test_first_visit_mc",),
        "computes G_t forward with gamma**k counted from the start of the episode, not from t",
    ),
    Wrong(
        "td0-bootstraps-terminal",
        "td0_update",
        "def td0_update(V, s, r, s_next, terminated, alpha, gamma):\n"
        "    V = np.array(V, dtype=float)\n"
        "    V[s] += alpha * (r + gamma * V[s_next] - V[s])\n"
        "    return V\n",
        ("test_td0_update",),
        "bootstraps from V[s_next] even when the step terminated",
    ),
    Wrong(
        "td0-wrong-sign",
        "td0_update",
        "def td0_update(V, s, r, s_next, terminated, alpha, gamma):\n"
        "    V = np.array(V, dtype=float)\n"
        "    target = r if terminated else r + gamma * V[s_next]\n"
        "    V[s] -= alpha * (target - V[s])\n"
        "    return V\n",
        ("test_td0_update",),
        "moves V(s) away from the target: V <- V - alpha * delta",
    ),
    Wrong(
        "td0-in-place",
        "td0_update",
        "def td0_update(V, s, r, s_next, terminated, alpha, gamma):\n"
        "    target = r if terminated else r + gamma * V[s_next]\n"
        "    V[s] += alpha * (target - V[s])\n"
        "    return V\n",
        ("test_td0_update",),
        "changes the caller's array instead of returning a new one, as the task asks",
    ),
    Wrong(
        "trace-decay-lambda-only",
        "accumulating_trace_update",
        "def accumulating_trace_update(e, s, gamma, lam):\n"
        "    e = np.asarray(e, dtype=float) * lam\n"
        "    e[s] += 1.0\n"
        "    return e\n",
        ("test_accumulating_trace_update",),
        "decays the trace by lambda only, forgetting gamma",
    ),
    Wrong(
        "trace-not-decayed",
        "accumulating_trace_update",
        "def accumulating_trace_update(e, s, gamma, lam):\n"
        "    e = np.array(e, dtype=float)\n"
        "    e[s] += 1.0\n"
        "    return e\n",
        ("test_accumulating_trace_update",),
        "never decays the trace",
    ),
    Wrong(
        "replacing-adds-one",
        "replacing_trace_update",
        "def replacing_trace_update(e, s, gamma, lam):\n"
        "    e = np.asarray(e, dtype=float) * (gamma * lam)\n"
        "    e[s] += 1.0\n"
        "    return e\n",
        ("test_replacing_trace_update",),
        "adds 1 to the visited state's trace (that is the accumulating trace)",
    ),
    Wrong(
        "td-lambda-traces-not-reset",
        "td_lambda_episode",
        "_e = None\n"
        "def td_lambda_episode(V, states, rewards, terminated, alpha, gamma, lam):\n"
        "    global _e\n"
        "    V = np.array(V, dtype=float)\n"
        "    if _e is None or len(_e) != len(V):\n"
        "        _e = np.zeros(len(V))\n"
        "    T = len(rewards)\n"
        "    for t in range(T):\n"
        "        s, s_next = states[t], states[t + 1]\n"
        "        _e *= gamma * lam\n"
        "        _e[s] += 1.0\n"
        "        bootstrap = 0.0 if (terminated and t == T - 1) else gamma * V[s_next]\n"
        "        V += alpha * (rewards[t] + bootstrap - V[s]) * _e\n"
        "    return V\n",
        ("test_td_lambda_episode",),
        "keeps the traces from one episode to the next instead of resetting them to zero",
    ),
    Wrong(
        "td-lambda-trace-not-decayed",
        "td_lambda_episode",
        "def td_lambda_episode(V, states, rewards, terminated, alpha, gamma, lam):\n"
        "    V = np.array(V, dtype=float)\n"
        "    e = np.zeros_like(V)\n"
        "    T = len(rewards)\n"
        "    for t in range(T):\n"
        "        s, s_next = states[t], states[t + 1]\n"
        "        e *= lam\n"
        "        e[s] += 1.0\n"
        "        bootstrap = 0.0 if (terminated and t == T - 1) else gamma * V[s_next]\n"
        "        V += alpha * (rewards[t] + bootstrap - V[s]) * e\n"
        "    return V\n",
        ("test_td_lambda_episode",),
        "decays the traces by lambda instead of gamma * lambda",
    ),
    Wrong(
        "td-lambda-bootstraps-terminal",
        "td_lambda_episode",
        "def td_lambda_episode(V, states, rewards, terminated, alpha, gamma, lam):\n"
        "    V = np.array(V, dtype=float)\n"
        "    e = np.zeros_like(V)\n"
        "    for t in range(len(rewards)):\n"
        "        s, s_next = states[t], states[t + 1]\n"
        "        e *= gamma * lam\n"
        "        e[s] += 1.0\n"
        "        V += alpha * (rewards[t] + gamma * V[s_next] - V[s]) * e\n"
        "    return V\n",
        ("test_td_lambda_episode",),
        "bootstraps from the stored value of the terminal state on the last step",
    ),
    Wrong(
        "td-lambda-wrong-sign",
        "td_lambda_episode",
        "def td_lambda_episode(V, states, rewards, terminated, alpha, gamma, lam):\n"
        "    V = np.array(V, dtype=float)\n"
        "    e = np.zeros_like(V)\n"
        "    T = len(rewards)\n"
        "    for t in range(T):\n"
        "        s, s_next = states[t], states[t + 1]\n"
        "        e *= gamma * lam\n"
        "        e[s] += 1.0\n"
        "        bootstrap = 0.0 if (terminated and t == T - 1) else gamma * V[s_next]\n"
        "        V -= alpha * (rewards[t] + bootstrap - V[s]) * e\n"
        "    return V\n",
        ("test_td_lambda_episode",),
        "applies the TD error with the wrong sign",
    ),
]
