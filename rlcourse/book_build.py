"""Whether this process renders for the built book: the one setting every view reads.

The book is built with no one watching: ``tools/build_book.py`` sets
``RLCOURSE_STATIC_WIDGETS=1`` (:data:`STATIC_ENV`), and then a slider panel is precomputed
over its grid (:mod:`rlcourse.widgets`) and a training loop prints one summary line instead of
a progress bar (:mod:`rlcourse.progress`). Both ask this module, so that a trainer's progress
bar does not depend on the slider code.
"""

from __future__ import annotations

import os

__all__ = ["STATIC_ENV", "static_mode"]

#: The environment variable the book build sets (to ``1``) to precompute every view.
STATIC_ENV = "RLCOURSE_STATIC_WIDGETS"


def static_mode() -> bool:
    """Whether views are precomputed for the built book.

    Returns
    -------
    bool
        True when ``RLCOURSE_STATIC_WIDGETS`` (:data:`STATIC_ENV`) is ``1``, ``true``, ``yes``
        or ``on`` (any case), as the book build sets it.
    """
    return os.environ.get(STATIC_ENV, "").strip().lower() in {"1", "true", "yes", "on"}
