"""The one error type the ``rlcourse`` command turns into a one-line message."""

from __future__ import annotations


class UserError(Exception):
    """Bad input from the person at the keyboard: printed as one line, exit status 2."""
