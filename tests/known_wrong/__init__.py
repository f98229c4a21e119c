"""Known-wrong implementations of the exercises: each must lose points (DESIGN.md, "Exercises
and grading"). They are how we know the tests test.

One module per assignment, ``exNN_topic.py``, defining ``ASSIGNMENT`` (its name) and ``CASES``
(a list of :class:`Wrong`). The grading round trip (``tests/test_grading_roundtrip.py``) swaps
each wrong source into the solution notebook, grades it with ``rlcourse grade`` beside the
real solution, and checks that every test cell named in ``loses`` scores below full marks.
"""

from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass


@dataclass(frozen=True)
class Wrong:
    """A plausible student mistake.

    Attributes
    ----------
    name : str
        Short id (letters, digits, ``-``); the fake student is ``wrong-<name>``.
    cell : str
        The nbgrader ``grade_id`` of the solution cell whose source is replaced.
    source : str
        The whole replacement cell source: the wrong implementation.
    loses : tuple of str
        Test-cell ``grade_id``s that must score below their points.
    why : str
        The mistake in words.
    """

    name: str
    cell: str
    source: str
    loses: tuple[str, ...]
    why: str = ""


def load() -> dict[str, list[Wrong]]:
    """Every assignment's known-wrong cases, by assignment name."""
    cases: dict[str, list[Wrong]] = {}
    for info in pkgutil.iter_modules(__path__):
        module = importlib.import_module(f"{__name__}.{info.name}")
        cases[module.ASSIGNMENT] = list(module.CASES)
    return cases
