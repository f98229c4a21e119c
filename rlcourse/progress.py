"""Progress bars for training loops: in a terminal, in JupyterLab, and in the built book.

A terminal gets tqdm's text bar (on stderr), JupyterLab its widget bar. The built book runs
with no one watching and keeps what a cell printed, so there a bar would leave a widget with no
kernel or a pile of carriage returns on the page: instead one line is printed when the loop
ends (``DQN: 50000 steps in 12.3 s``). The book build is recognised the way the sliders
recognise it (:func:`rlcourse.book_build.static_mode`), without importing the sliders.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from rlcourse.book_build import static_mode

__all__ = ["progress_bar"]


class _Summary:
    """The book's rendering: silent while running, one line at the end."""

    def __init__(self, total: int, desc: str, unit: str) -> None:
        self.total, self.desc, self.unit = total, desc, unit
        self.n = 0
        self.postfix: dict[str, Any] = {}
        self._start = time.perf_counter()
        self._closed = False

    def update(self, n: int = 1) -> None:
        self.n += n

    def set_postfix(self, **values: Any) -> None:
        self.postfix = values

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        seconds = time.perf_counter() - self._start
        extra = "".join(f", {k} {v}" for k, v in self.postfix.items())
        print(f"{self.desc}: {self.n} {self.unit}s in {seconds:.1f} s{extra}", file=sys.stdout)

    def __enter__(self) -> _Summary:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Silent(_Summary):
    def close(self) -> None:
        self._closed = True


def _in_notebook_kernel() -> bool:
    shell = sys.modules.get("IPython")
    if shell is None:
        return False
    ip = shell.get_ipython()
    return ip is not None and type(ip).__name__ == "ZMQInteractiveShell"


def progress_bar(total: int, *, desc: str, enabled: bool = True, unit: str = "step") -> Any:
    """A progress bar over ``total`` units of work.

    Parameters
    ----------
    total : int
        Units of work (environment steps, episodes).
    desc : str
        What is running, e.g. ``"DQN"``.
    enabled : bool
        ``False`` gives a silent bar with the same methods (a trainer's ``progress=False``).
    unit : str
        The unit's name, singular.

    Returns
    -------
    object
        With ``update(n)``, ``set_postfix(**values)``, ``close()``; usable as a context manager.
    """
    if not enabled:
        return _Silent(total, desc, unit)
    if static_mode():
        return _Summary(total, desc, unit)
    if _in_notebook_kernel():
        from tqdm.notebook import tqdm as notebook_tqdm

        return notebook_tqdm(total=total, desc=desc, unit=unit)
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, mininterval=0.5, dynamic_ncols=True)
