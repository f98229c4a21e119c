"""nbgrader preprocessors that keep one bad submission from costing more than its own points.

- :class:`BoundedExecute` bounds a whole notebook, not only each cell (nbgrader's timeout is
  per cell, so a notebook of many slow cells could run for ever), and does not count against
  a notebook the time its kernel spent waiting for a CPU on a loaded machine (nbgrader's
  wall-clock timeout fails honest cells when the machine is busy).
- :class:`StderrNotCounted` keeps a warning from zeroing a test cell that passed: nbgrader
  scores any test cell that wrote to stderr as 0, yet a correct function that
  happens to warn deserves its points. The text is kept, moved to stdout with a label.
- :class:`HideHiddenTests` strips hidden-test source and the tracebacks that would quote it
  from the feedback a student receives (nbgrader issues #917 and #1363).
- :class:`GradingNotes` puts the reasons found while grading (a repaired cell, a timeout, a
  warning) at the top of the feedback.
"""

from __future__ import annotations

import os
import re
import time
from pathlib import Path
from typing import Any

from jupyter_core.utils import ensure_async
from nbconvert.exporters.exporter import ResourcesDict
from nbformat.notebooknode import NotebookNode
from nbformat.v4 import new_markdown_cell
from nbgrader import utils
from nbgrader.preprocessors import Execute, NbGraderPreprocessor
from traitlets import Dict, Float, Integer, List, Unicode

STDERR_LABEL = "[stderr, not counted against this test]\n"
HIDDEN_RE = re.compile(r"[ \t]*### BEGIN HIDDEN TESTS.*?### END HIDDEN TESTS[ \t]*\n?", re.S)
HIDDEN_PLACEHOLDER = "# (hidden tests ran here)\n"
ANSI_RE = re.compile(r"\x1b\[[0-9;]*m")


class BoundedExecute(Execute):
    """nbgrader's :class:`~nbgrader.preprocessors.Execute` with a budget for the whole notebook.

    Each cell gets ``min(timeout, time left)`` seconds; once the budget is spent every further
    cell times out at once (it is interrupted and marked as an error), so a notebook never runs
    much past ``notebook_timeout`` even when its kernel ignores interrupts. The budget works
    through nbclient's public ``timeout_func`` hook, not a private method.

    A notebook's outputs are capped at ``max_output_bytes`` while it runs: a cell printing
    without end would otherwise fill the grader's memory before any limit applied.

    Both limits are on the time the notebook had, not on the clock: the time the kernel's
    main thread spent ready to run but waiting for a CPU (the kernel's run-queue wait, from
    ``/proc/<pid>/schedstat``) is given back, so a cell that needs 5 s of a CPU passes on a
    machine loaded ten times over, while an infinite loop (busy or sleeping) still stops
    after ``timeout`` seconds of its own. What is given back is bounded: no cell runs longer
    than ``max_stretch`` times its limit on the clock.
    """

    notebook_timeout = Integer(
        180, help="Seconds the whole notebook may run; later cells then fail at once."
    ).tag(config=True)

    max_output_bytes = Integer(
        2_000_000, help="Bytes of output kept per notebook; the rest is dropped."
    ).tag(config=True)

    extra_arguments = List(
        ["--HistoryManager.hist_file=:memory:", "--IPKernelApp.log_level=ERROR"],
        help="Kernel arguments: no history file, and no start-up chatter on stderr.",
    ).tag(config=True)

    max_stretch = Float(
        10.0, help="At most this many times a limit on the clock, however loaded the machine."
    ).tag(config=True)

    _deadline: float | None = None
    _output_bytes: int = 0
    _kernel_pid: int | None = None
    _cell: tuple[float, float, int] | None = None  # (start, queue wait then, limit) of a cell
    _waited_at_start: float = 0.0

    def preprocess(self, nb: NotebookNode, resources: Any = None, km: Any = None) -> Any:
        self._deadline = None  # starts with the first cell: a slow kernel start is not counted
        self._output_bytes = 0
        self._kernel_pid = None
        self._cell = None
        self.timeout_func = self._time_left
        try:
            return super().preprocess(nb, resources, km=km)
        finally:
            self._deadline = None
            self._cell = None

    def _time_left(self, cell: NotebookNode | None) -> int | None:
        base = self.timeout if self.timeout is not None and self.timeout > 0 else None
        now, waited = time.monotonic(), self._queue_wait()
        if self._deadline is None:
            self._deadline = now + self.notebook_timeout
            self._waited_at_start = waited
        most = (self.max_stretch - 1) * self.notebook_timeout
        credit = min(waited - self._waited_at_start, most)
        left = max(1, int(self._deadline + credit - now))
        limit = left if base is None else min(base, left)
        self._cell = (now, waited, limit)
        return limit

    async def _async_handle_timeout(self, timeout: int, cell: NotebookNode | None = None) -> Any:
        """nbclient's hook for a cell with no reply after ``timeout`` s on the clock: while the
        cell has had less than its limit of time of its own, let it run on; then interrupt it.

        The time given back is waited for here, for as long as the cell still has (or until
        its reply arrives), and not by returning to nbclient: nbclient would wait a whole
        ``timeout`` again before asking, so a cell whose kernels had waited even a few ms for
        a CPU (nearly every cell that runs to its limit) cost twice its limit.
        """
        if cell is not None and self._cell is not None:
            start, waited, limit = self._cell
            while True:
                elapsed = time.monotonic() - start
                own = elapsed - (self._queue_wait() - waited)
                if own >= limit or elapsed >= self.max_stretch * limit:
                    break
                rest = min(limit - own, self.max_stretch * limit - elapsed)
                # Checked at least every second: nbclient stopped watching the kernel's
                # heartbeat when its wait ran out, and a dead kernel must not be waited for.
                if await self._reply_ready(min(max(rest, 0.05), 1.0)):
                    return None  # nbclient reads it (a stray message brings it back here)
                await self._async_check_alive()
        return await super()._async_handle_timeout(timeout, cell)

    async def _reply_ready(self, seconds: float) -> bool:
        """Wait up to ``seconds`` for a message on the shell channel without reading it (the
        way nbclient's own wait polls the socket); True when one is there."""
        assert self.kc is not None
        channel = self.kc.shell_channel
        events = await ensure_async(channel.socket.poll(timeout=int(seconds * 1000)))
        return bool(events)

    def _queue_wait(self) -> float:
        """Seconds the kernel's main thread has waited for a CPU (0.0 where unknown)."""
        return queue_wait_of(self._kernel_pid or self._find_kernel())

    def kernel_cpu(self) -> float:
        """CPU seconds the kernel has used so far, with the processes it started and waited
        for (0.0 where unknown). A sandboxed kernel is killed with its pid namespace and
        never reaped into anyone's resource usage, so this is the only record of it."""
        return cpu_of(self._kernel_pid or self._find_kernel())

    def _find_kernel(self) -> int | None:
        """The kernel's pid: the launched process or, behind a sandbox's launchers, the
        nearest process below it running ``ipykernel_launcher`` (nearest first, so a process
        the student's code started can never be taken for it)."""
        root = getattr(getattr(self.km, "provisioner", None), "pid", None)
        level = [root] if root else []
        for _ in range(6):
            for pid in level:
                try:
                    argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
                    comm = Path(f"/proc/{pid}/comm").read_text().strip()
                except OSError:
                    continue
                if b"ipykernel_launcher" in argv and comm not in ("bwrap", "setpriv", "prlimit"):
                    self._kernel_pid = pid
                    return pid
            level = [int(c) for pid in level for c in _children(pid)]
        return None

    def output(self, outs, msg, display_id, cell_index):  # noqa: ANN001, ANN201 -- nbclient's
        if msg.get("msg_type") == "error":  # errors decide scores: never dropped
            return super().output(outs, msg, display_id, cell_index)
        size = len(str(msg.get("content", "")))
        if self._output_bytes + size > self.max_output_bytes:
            if self._output_bytes <= self.max_output_bytes:
                self._output_bytes = self.max_output_bytes + 1
                note = f"[output beyond {self.max_output_bytes} bytes was dropped]\n"
                outs.append(NotebookNode(output_type="stream", name="stdout", text=note))
            return None
        self._output_bytes += size
        return super().output(outs, msg, display_id, cell_index)


def queue_wait_of(pid: int | None) -> float:
    """Seconds process ``pid``'s main thread has waited for a CPU (0.0 where unknown)."""
    if pid is None:
        return 0.0
    try:
        return int(Path(f"/proc/{pid}/schedstat").read_text().split()[1]) / 1e9
    except (OSError, ValueError, IndexError):
        return 0.0


def cpu_of(pid: int | None) -> float:
    """CPU seconds of process ``pid`` with the children it waited for (0.0 where unknown)."""
    if pid is None:
        return 0.0
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return sum(int(f) for f in fields[11:15]) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return 0.0


def _children(pid: int) -> list[str]:
    try:
        return Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except OSError:
        return []


class StderrNotCounted(NbGraderPreprocessor):
    """Relabel a test cell's stderr output as stdout so that nbgrader scores the assertions.

    ``notes`` collects, per grade id, the first line of what was written, for the summary.
    """

    def preprocess(
        self, nb: NotebookNode, resources: ResourcesDict
    ) -> tuple[NotebookNode, ResourcesDict]:
        resources.setdefault("rlcourse_stderr", {})
        return super().preprocess(nb, resources)

    def preprocess_cell(
        self, cell: NotebookNode, resources: ResourcesDict, cell_index: int
    ) -> tuple[NotebookNode, ResourcesDict]:
        if cell.cell_type != "code" or not utils.is_grade(cell):
            return cell, resources
        for output in cell.outputs:
            if output.output_type == "stream" and output.name == "stderr":
                first = next((ln for ln in output.text.splitlines() if ln.strip()), "")
                resources["rlcourse_stderr"].setdefault(
                    cell.metadata.nbgrader["grade_id"], first.strip()
                )
                output.name = "stdout"
                output.text = STDERR_LABEL + output.text
        return cell, resources


def strip_hidden_tests(source: str) -> str:
    """Replace every hidden-test region of ``source`` with a one-line placeholder."""
    return HIDDEN_RE.sub(HIDDEN_PLACEHOLDER, source)


class HideHiddenTests(NbGraderPreprocessor):
    """Remove hidden-test source, and tracebacks that quote it, from feedback."""

    def preprocess_cell(
        self, cell: NotebookNode, resources: ResourcesDict, cell_index: int
    ) -> tuple[NotebookNode, ResourcesDict]:
        if cell.cell_type != "code" or "### BEGIN HIDDEN TESTS" not in cell.source:
            return cell, resources
        cell.source = strip_hidden_tests(cell.source)
        for output in cell.outputs:
            if output.output_type == "error":
                # The last traceback frame shows the failing line, which may be hidden code;
                # the assertion message alone says what was wrong.
                output.traceback = [f"{output.ename}: {ANSI_RE.sub('', output.evalue)}"]
        return cell, resources


class GradingNotes(NbGraderPreprocessor):
    """Insert a markdown cell listing the grading notes for this student at the top."""

    notes = Dict({}, help="student id -> list of notes found while grading this submission").tag(
        config=True
    )
    heading = Unicode("Notes from the grader").tag(config=True)
    footer = List([]).tag(config=True)

    def preprocess(
        self, nb: NotebookNode, resources: ResourcesDict
    ) -> tuple[NotebookNode, ResourcesDict]:
        student = resources.get("nbgrader", {}).get("student")
        notes = self.notes.get(student, [])
        if notes:
            body = "\n".join(f"- {note}" for note in notes)
            nb.cells.insert(0, new_markdown_cell(f"**{self.heading}**\n\n{body}"))
        return nb, resources
