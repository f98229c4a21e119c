"""Where a test's work happens: two helpers a test cell uses so that grading stays fast.

At grading, test cells run in the trusted kernel and each call of a student's function is a
round trip to the student's kernel (:mod:`rlcourse.grading.evidence`), about a tenth of a
millisecond. A test that calls a function thousands of times says so:

- :func:`repeated` asks for ``n`` results of one call in one round trip. Used for samples: the
  student's kernel draws them, the test computes the statistic. In a student's own kernel it
  is a plain loop.
- :func:`student_side` marks a function of a locked set-up cell (a training loop built from
  the student's pieces) that runs where the student's code runs: at grading it is called in
  the student's kernel and what it returns comes back as evidence (numbers, arrays, a network
  as its parameters), which the test then judges in the trusted kernel. In a student's own
  kernel it does nothing. Since the student's kernel runs it, its result is only as good as
  the student's kernel says: judge what it returns (evaluate the returned network on the
  test's own seeds) rather than trust numbers it computed about itself.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

#: Largest ``n`` a single :func:`repeated` may ask for.
MAX_DRAWS = 1_000_000


def repeated(n: int, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> list[Any]:
    """``[fn(*args, **kwargs) for _ in range(n)]``, in one round trip when ``fn`` is the
    student's function called from the grader. Arguments changed in place (a generator's
    state) carry over from one call to the next, as in the loop."""
    if not isinstance(n, int) or not 0 <= n <= MAX_DRAWS:
        raise ValueError(f"repeated: n must be an int in 0..{MAX_DRAWS}")
    remote = getattr(fn, "_rlcourse_repeat", None)
    if remote is not None:
        out = remote(n, args, kwargs)
        if not isinstance(out, list) or len(out) != n:
            raise TypeError(f"repeated: expected {n} results from the student's kernel")
        return out
    return [fn(*args, **kwargs) for _ in range(n)]


def student_side(fn: F) -> F:
    """Mark ``fn`` (defined in a locked set-up cell) as running in the student's kernel at
    grading. The grader finds the mark in the cell's source; here it changes nothing."""
    return fn
