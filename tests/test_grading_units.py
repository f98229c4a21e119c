"""The grading pieces one at a time: attribution, split cells, the notebook time limit, the
one definition of the course layout, and feedback that says why it failed."""

from __future__ import annotations

import base64
import copy
import subprocess
import sys
import time
from pathlib import Path

import nbformat
from traitlets.config import Config
from traitlets.config.loader import PyFileConfigLoader

from rlcourse.grading.collect import choose
from rlcourse.grading.course import STATE_DIR, nbgrader_config
from rlcourse.grading.feedback import write_feedback
from rlcourse.grading.notebooks import repair
from rlcourse.grading.preprocessors import BoundedExecute
from rlcourse.grading.results import StudentResult
from tests.conftest import ROOT
from tests.grading_helpers import cell, release, solution, write_submission

A = "ex01-mdp"


def _stamped(folder: Path, student: str, stamp: str, *, claims: str | None = None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = write_submission(folder, A, student, release(A))
    nb = nbformat.read(path, 4)
    nb.metadata["rlcourse"]["submitted_at"] = stamp
    if claims:
        nb.metadata["rlcourse"]["student"] = claims
    nbformat.write(nb, path)
    return path


def test_identity_comes_from_the_file_name_not_the_metadata(tmp_path) -> None:
    path = _stamped(tmp_path, "s002", "2026-01-01T00:00:00+00:00", claims="s001")
    subs, problems, decisions = choose([path], A)
    assert problems == [] and decisions == []
    assert [s.student for s in subs] == ["s002"]
    assert "'s001'" in subs[0].notes[0], "the mismatch is reported"


def test_collected_layout_and_timestamp(tmp_path) -> None:
    dest = tmp_path / "submitted" / "bob" / A
    dest.mkdir(parents=True)
    nbformat.write(release(A), dest / f"{A}.ipynb")
    (dest / "timestamp.txt").write_text("2026-02-03 04:05:06.789 UTC")
    subs, problems, _ = choose([tmp_path / "submitted"], A)
    assert problems == []
    assert [(s.student, s.submitted_at[:19]) for s in subs] == [("bob", "2026-02-03T04:05:06")]


def test_two_files_the_newest_is_graded_wherever_it_is_given(tmp_path) -> None:
    new = _stamped(tmp_path / "a", "s1", "2026-01-02T00:00:00+00:00")
    old = _stamped(tmp_path / "b", "s1", "2026-01-01T00:00:00+00:00")
    for order in ([new, old], [old, new]):
        subs, _, decisions = choose(order, A)
        assert [s.path for s in subs] == [new]
        assert len(decisions) == 1 and f"graded {new}" in decisions[0]
        assert f"kept {old}" in decisions[0] and "not graded" in decisions[0]


def test_files_of_nobody_are_problems(tmp_path) -> None:
    stray = tmp_path / "essay.ipynb"
    nbformat.write(release(A), stray)
    subs, problems, _ = choose([stray], A)
    assert subs == [] and "no student id" in problems[0]


def test_a_split_answer_cell_is_joined_back() -> None:
    nb = solution(A)
    c = cell(nb, "mc_value_estimate")
    i = nb.cells.index(c)
    lines = c.source.splitlines(keepends=True)
    first, second = copy.deepcopy(c), copy.deepcopy(c)
    first.source, second.source = "".join(lines[:3]), "".join(lines[3:])
    nb.cells[i : i + 1] = [first, second]
    fixed, notes = repair(nb, release(A))
    assert cell(fixed, "mc_value_estimate").source.strip() == c.source.strip()
    assert len(fixed.cells) == len(solution(A).cells)
    assert "split in 2 parts" in notes[0]


def test_the_notebook_time_limit_stops_a_notebook_of_slow_cells() -> None:
    # Five cells of 4 s each, 10 s per cell allowed, 6 s for the notebook: each cell alone
    # passes, so only the notebook budget can make the later cells fail.
    nb = nbformat.v4.new_notebook(
        cells=[nbformat.v4.new_code_cell("import time\ntime.sleep(4)") for _ in range(5)]
    )
    c = Config()
    c.BoundedExecute.timeout = 10
    c.BoundedExecute.notebook_timeout = 6
    executor = BoundedExecute(config=c)
    executor.allow_errors = True
    executor.interrupt_on_timeout = True
    executor.log.setLevel("CRITICAL")
    nb, _ = executor.preprocess(nb, {"metadata": {"path": str(ROOT)}})
    errors = [any(o.output_type == "error" for o in c.outputs) for c in nb.cells]
    assert errors[0] is False, "the first cell fits in the budget"
    assert all(errors[2:]), f"cells ran past the notebook budget: {errors}"


def test_time_spent_waiting_for_a_cpu_is_not_counted_against_a_cell() -> None:
    # Seven busy processes on the test machine's cores: the kernel gets a fraction of a core,
    # so a cell needing 2 s of CPU takes several seconds on the clock. With 3 s allowed per
    # cell it must pass (a wall-clock limit fails it), and an infinite loop must still stop.
    nb = nbformat.v4.new_notebook(
        cells=[
            nbformat.v4.new_code_cell(
                "import time\nt = time.process_time()\n"
                "while time.process_time() - t < 2:\n    pass\nprint('done')"
            ),
            nbformat.v4.new_code_cell("while True:\n    pass"),
        ]
    )
    c = Config()
    c.BoundedExecute.timeout = 3
    c.BoundedExecute.notebook_timeout = 120
    executor = BoundedExecute(config=c)
    executor.allow_errors = True
    executor.interrupt_on_timeout = True
    executor.log.setLevel("CRITICAL")
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(7)]
    try:
        start = time.monotonic()
        nb, _ = executor.preprocess(nb, {"metadata": {"path": str(ROOT)}})
        seconds = time.monotonic() - start
    finally:
        for proc in busy:
            proc.kill()
            proc.wait()
    first, loop = nb.cells
    assert [o.get("text") for o in first.outputs] == ["done\n"], first.outputs
    assert any(o.output_type == "error" for o in loop.outputs), "the loop was not stopped"
    assert seconds < 2 + 10 * 3 + 30, f"the loop ran past max_stretch: {seconds:.0f} s"


def test_the_course_layout_is_defined_once() -> None:
    loaded = PyFileConfigLoader("nbgrader_config.py", path=str(ROOT)).load_config()
    ours = nbgrader_config(ROOT, state=ROOT / STATE_DIR)
    for key, value in ours.CourseDirectory.items():
        assert loaded.CourseDirectory[key] == value, key
    assert loaded.Execute.timeout == ours.BoundedExecute.timeout


def test_a_failed_feedback_page_records_why(tmp_path) -> None:
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("1")])
    nb.cells[0].metadata["nbgrader"] = "not a dict"  # the exporter cannot read this
    result = StudentResult(student="s1", source=tmp_path / "x.ipynb", max_score=10)
    path = write_feedback(nb, result, tmp_path, A)
    assert path.is_file()
    assert any("could not be made" in n for n in result.notes), result.notes
    assert "could not be made" in path.read_text()


def test_the_feedback_exporter_gives_nbconverts_page_without_its_soup_pass() -> None:
    """The feedback page skips nbconvert's BeautifulSoup pass (0.45 s a page): the text of
    the page is the same, and every image still gets an alt text."""
    import bs4
    from nbconvert.exporters import HTMLExporter

    from rlcourse.grading.feedback import _exporter

    nb = solution(A)
    png = base64.b64encode(b"\x89PNG\r\n\x1a\n").decode()  # the page only embeds it
    nb.cells[1].outputs = [nbformat.v4.new_output("display_data", data={"image/png": png})]
    for c in nb.cells:
        meta = c.metadata.get("nbgrader")
        if meta:
            meta.update(comment=None, score=1, points=meta.get("points", 1))
    resources = {"nbgrader": dict(notebook=A, assignment=A, student="s", score=1, max_score=2,
                                  late_penalty=0)}  # fmt: skip
    ours, _ = _exporter().from_notebook_node(nb, resources=copy.deepcopy(resources))
    theirs, _ = HTMLExporter(config=_exporter().config).from_notebook_node(
        nb, resources=copy.deepcopy(resources)
    )
    soup, reference = (
        bs4.BeautifulSoup(ours, "html.parser"),
        bs4.BeautifulSoup(theirs, "html.parser"),
    )
    assert soup.get_text() == reference.get_text()
    images = soup.find_all("img")
    assert images and all(img.get("alt") for img in images)
    assert len(images) == len(reference.find_all("img"))


def test_highlighting_is_remembered_without_changing_a_page() -> None:
    """The feedback exporter highlights each code source once per worker: a page made with
    what earlier pages highlighted is the page a fresh exporter makes, and a cell a student
    changed is highlighted anew."""
    from rlcourse.grading.feedback import _exporter, _FeedbackExporter

    def graded(nb: nbformat.NotebookNode) -> nbformat.NotebookNode:
        for c in nb.cells:
            meta = c.metadata.get("nbgrader")
            if meta:
                meta.update(comment=None, score=1, points=meta.get("points", 1))
        return nb

    resources = {"nbgrader": dict(notebook=A, assignment=A, student="s", score=1, max_score=2,
                                  late_penalty=0)}  # fmt: skip
    first, second = graded(solution(A)), graded(solution(A))
    cell(second, "discounted_return").source = "def discounted_return(r, g):\n    return 12345.0\n"
    pages = [
        _exporter().from_notebook_node(nb, resources=copy.deepcopy(resources))[0]
        for nb in (first, second)
    ]
    fresh, _ = _FeedbackExporter(config=_exporter().config).from_notebook_node(
        second, resources=copy.deepcopy(resources)
    )
    assert pages[1] == fresh
    assert "12345" in pages[1] and "12345" not in pages[0]


def test_a_kernel_is_ready_with_its_start_up_messages_read() -> None:
    """The grader's kernel client reads the status messages of its start-up requests up to
    the last one (not until 0.2 s of silence, as upstream): none is left for the first cell,
    and the kernel answers."""
    import asyncio
    from queue import Empty

    from rlcourse.grading.sandbox import SandboxKernelClient, SandboxKernelManager

    async def start() -> tuple[list[dict], dict]:
        km = SandboxKernelManager(isolated=False)
        await km.start_kernel(extra_arguments=["--IPKernelApp.log_level=ERROR"])
        kc = km.client()
        assert isinstance(kc, SandboxKernelClient)
        kc.start_channels()
        left = []
        try:
            await kc.wait_for_ready(timeout=120)
            while True:
                try:
                    left.append(await kc.iopub_channel.get_msg(timeout=1))
                except Empty:
                    break
            reply = await kc.execute("1 + 1", reply=True, timeout=60)
        finally:
            kc.stop_channels()
            await km.shutdown_kernel(now=True)
        return left, reply

    left, reply = asyncio.run(start())
    ours = [m for m in left if m["parent_header"].get("msg_type") == "kernel_info_request"]
    assert ours == [], ours
    assert reply["content"]["status"] == "ok"
