"""Known-wrong answers to ex01-mdp, each a small change of the solution."""

from functools import partial

from tests.known_wrong import Wrong, changed

ASSIGNMENT = "ex01-mdp"
edit = partial(changed, ASSIGNMENT)

CASES = [
    Wrong(
        "no-discount",
        "discounted_return",
        edit(
            "discounted_return",
            ("np.sum(rewards * gamma ** np.arange(len(rewards)))", "np.sum(rewards)"),
        ),
        ("test_discounted_return",),
        "forgets gamma: sums the rewards",
    ),
    Wrong(
        "discount-off-by-one",
        "discounted_return",
        edit("discounted_return", ("np.arange(len(rewards))", "np.arange(1, len(rewards) + 1)")),
        ("test_discounted_return",),
        "discounts the first reward too (gamma**(k+1))",
    ),
    Wrong(
        "drops-last-reward",
        "discounted_return",
        edit(
            "discounted_return",
            (
                "rewards = np.asarray(rewards, dtype=float)",
                "rewards = np.asarray(rewards, dtype=float)[:-1]",
            ),
        ),
        ("test_discounted_return",),
        "an off-by-one slice that leaves out the last reward",
    ),
    Wrong(
        "forgets-return",
        "discounted_return",
        edit("discounted_return", ("return float(", "G = float(")),
        ("test_discounted_return",),
        "computes the return but forgets to return it",
    ),
    Wrong(
        "transposed-P",
        "recycling_robot",
        edit(
            "recycling_robot",
            ("P[HIGH, SEARCH, LOW] = 1 - alpha", "P[LOW, SEARCH, HIGH] = 1 - alpha"),
            ("P[LOW, SEARCH, HIGH] = 1 - beta", "P[HIGH, SEARCH, LOW] = 1 - beta"),
        ),
        ("test_recycling_robot",),
        "indexes P as [s', a, s]",
    ),
    Wrong(
        "reward-not-expected",
        "recycling_robot",
        edit("recycling_robot", ("beta * r_search + (1 - beta) * r_rescue", "r_search")),
        ("test_recycling_robot",),
        "ignores the rescue penalty: R is not the expected reward",
    ),
    Wrong(
        "policy-not-normalised",
        "epsilon_soft_policy",
        edit("epsilon_soft_policy", ("+= 1.0 - epsilon", "= 1.0")),
        ("test_epsilon_soft_policy",),
        "gives the preferred action probability 1 on top of epsilon/n: rows do not sum to 1",
    ),
    Wrong(
        "mc-undiscounted",
        "mc_value_estimate",
        edit("mc_value_estimate", ("            discount *= gamma\n", "")),
        ("test_mc_value_estimate",),
        "forgets to discount the sampled rewards",
    ),
    Wrong(
        "mc-global-random",
        "mc_value_estimate",
        edit(
            "mc_value_estimate",
            ("a = rng.choice(", "a = np.random.choice("),
            ("s = rng.choice(", "s = np.random.choice("),
        ),
        ("test_mc_value_estimate",),
        "uses the global np.random instead of rng: not reproducible",
    ),
    Wrong(
        "mc-own-generator",
        "mc_value_estimate",
        edit(
            "mc_value_estimate",
            ("    total = 0.0\n", "    total = 0.0\n    rng = np.random.default_rng(0)\n"),
        ),
        ("test_mc_value_estimate",),
        "makes a generator of its own with a fixed seed, ignoring the rng it is given",
    ),
    Wrong(
        "mc-state-not-reset",
        "mc_value_estimate",
        edit(
            "mc_value_estimate",
            ("    total = 0.0\n", "    total, s = 0.0, start\n"),
            ("s, g, discount = start, 0.0, 1.0", "g, discount = 0.0, 1.0"),
        ),
        ("test_mc_value_estimate",),
        "starts each episode where the last one ended instead of at start",
    ),
]
