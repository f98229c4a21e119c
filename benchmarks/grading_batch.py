"""A class's batch: ``rlcourse grade`` on N honest ex01 submissions, serial and parallel,
against nbgrader's own serial ``autograde`` (plus ``generate_feedback``) on the same files.

    .venv/bin/python benchmarks/grading_batch.py [N] [--rlcourse-only] [--parallel-only]
        [--assignment NAME]                                # N = 100 and ex01-mdp by default

``--rlcourse-only`` skips nbgrader's runs (most of the time of a small development batch)
and writes ``grading_batch-rlcourse-only.json`` instead; ``--parallel-only`` also skips the
``--jobs 1`` run (a class of 200 on a deep exercise: the time an instructor waits);
``--assignment`` grades another exercise's solution (the file name then says which).

Prints a table with the load average beside it (on a shared machine the times mean little
without it) and writes ``benchmarks/results/grading_batch.json``. Target (issue 7): 100
submissions in <= 90 s on 2 cores with the default ``--jobs``, and >= 2x faster than
nbgrader's serial autograde. Not part of the test suite; nothing here asserts a time.

``grades.csv`` (student, assignment, score, max_score: no time stamp in it) of the serial
and the parallel run are compared byte for byte; when they differ, the rows that differ are
written to the JSON with the grader's notes on those students (a timeout says so there).
"""

from __future__ import annotations

import csv
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
sys.path.insert(0, str(ROOT))
A = "ex01-mdp"


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"
    return env


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _kernels_cpu(out: Path) -> float:
    """CPU seconds of the sandboxed kernels of the results in ``out`` (killed with their pid
    namespace, they are never reaped into this process's resource usage)."""
    paths = (out / "results" / A).glob("*.json")
    return sum(json.loads(p.read_text()).get("kernel_cpu_seconds", 0.0) for p in paths)


def _run(args: list[str], result: dict, key: str, out: Path | None = None) -> None:
    """Run ``args``; put its wall seconds in ``result[key + "_s"]`` and its CPU seconds,
    the kernels it ran included, in ``result[key + "_cpu_s"]`` (for an ``rlcourse`` run
    into ``out``, the kernels' CPU as its results record it)."""
    start, cpu = time.perf_counter(), _children_cpu()
    before = _kernels_cpu(out) if out else 0.0
    proc = subprocess.run(args, env=_env(), capture_output=True, text=True, cwd=ROOT)
    result[key + "_s"] = time.perf_counter() - start
    kernels = (_kernels_cpu(out) - before) if out else 0.0
    result[key + "_cpu_s"] = _children_cpu() - cpu + kernels
    if proc.returncode != 0:
        raise SystemExit(
            f"{' '.join(args[:3])} failed:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}"
        )


def _differences(a: Path, b: Path) -> list[dict]:
    """Rows of ``grades.csv`` that differ between grading folders ``a`` and ``b``, each with
    both runs' notes on that student."""

    def rows(out: Path) -> dict[str, dict]:
        with (out / "grades.csv").open(newline="") as handle:
            return {r["student"]: r for r in csv.DictReader(handle)}

    def notes(out: Path, student: str) -> list[str]:
        path = out / "results" / A / f"{student}.json"
        return json.loads(path.read_text())["notes"] if path.is_file() else ["no result"]

    ra, rb = rows(a), rows(b)
    return [
        {
            "student": s,
            a.name: ra.get(s),
            b.name: rb.get(s),
            "notes": {a.name: notes(a, s), b.name: notes(b, s)},
        }
        for s in sorted(set(ra) | set(rb))
        if ra.get(s) != rb.get(s)
    ]


def main(n: int = 100, *, nbgrader: bool = True, serial: bool = True) -> dict:
    from rlcourse.grading.grade import default_jobs
    from rlcourse.grading.release import generate
    from tests.grading_helpers import solution, write_submission

    result: dict = {"submissions": n, "cores": default_jobs(), "load_before": os.getloadavg()}
    with tempfile.TemporaryDirectory(prefix="grading-batch-") as tmp:
        tmp = Path(tmp)
        folder = tmp / "subs"
        folder.mkdir()
        files = [write_submission(folder, A, f"s{i:03d}", solution(A)) for i in range(n)]
        grade = [str(BIN / "rlcourse"), "grade", A, *map(str, files)]
        g1, gn = tmp / "g1", tmp / "gN"
        if serial:
            _run([*grade, "--out", str(g1), "--jobs", "1"], result, "rlcourse_jobs_1", g1)
        _run([*grade, "--out", str(gn)], result, "rlcourse_default_jobs", gn)
        _run([*grade, "--out", str(gn)], result, "rlcourse_rerun_nothing_to_do", gn)
        with (gn / "grades.csv").open(newline="") as handle:
            rows = list(csv.DictReader(handle))
        result["full_marks"] = sum(r["score"] == r["max_score"] for r in rows)
        # Every submission is the solution: one short of full marks is the grader's fault.
        result["not_full"] = []
        for r in rows:
            if r["score"] != r["max_score"]:
                graded = json.loads((gn / "results" / A / f"{r['student']}.json").read_text())
                lost = [c for c in graded["cells"] if c["score"] < c["max_score"]]
                result["not_full"].append(
                    {"student": r["student"], "notes": graded["notes"], "lost": lost}
                )
        same = serial and (g1 / "grades.csv").read_bytes() == (gn / "grades.csv").read_bytes()
        result["csv_identical"] = same if serial else None
        result["csv_differences"] = [] if same or not serial else _differences(g1, gn)
        if not nbgrader:
            result["load_after"] = os.getloadavg()
            return result

        # nbgrader's own pipeline, serial, in its own layout (same submissions, no sandbox).
        state = tmp / "nb"
        generate(ROOT, [A], release=state / "release", state=state)
        for path in files:
            student = path.stem.split("--")[1]
            dest = state / "submitted" / student / A
            dest.mkdir(parents=True)
            (dest / f"{A}.ipynb").write_bytes(path.read_bytes())
        common = [
            f"--CourseDirectory.root={ROOT}",
            f"--CourseDirectory.submitted_directory={state / 'submitted'}",
            f"--CourseDirectory.autograded_directory={state / 'autograded'}",
            f"--CourseDirectory.feedback_directory={state / 'feedback'}",
            f"--CourseDirectory.db_url=sqlite:///{state / 'gradebook.db'}",
            "--force",
        ]
        _run(
            [str(BIN / "nbgrader"), "autograde", A, "--create", *common],
            result,
            "nbgrader_autograde",
        )
        _run([str(BIN / "nbgrader"), "generate_feedback", A, *common], result, "nbgrader_feedback")
    result["load_after"] = os.getloadavg()
    nb_total = result["nbgrader_autograde_s"] + result["nbgrader_feedback_s"]
    result["speedup_vs_nbgrader"] = nb_total / result["rlcourse_default_jobs_s"]
    return result


if __name__ == "__main__":
    flags = {"--rlcourse-only", "--parallel-only"}
    argv = sys.argv[1:]
    if "--assignment" in argv:
        at = argv.index("--assignment")
        A = argv[at + 1]
        del argv[at : at + 2]
    only = "--rlcourse-only" in argv or "--parallel-only" in argv
    args = [a for a in argv if a not in flags]
    res = main(
        int(args[0]) if args else 100, nbgrader=not only, serial="--parallel-only" not in argv
    )
    res["assignment"] = A
    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    name = "grading_batch-rlcourse-only.json" if only else "grading_batch.json"
    if A != "ex01-mdp":
        name = name.replace(".json", f"-{A}-{res['submissions']}.json")
    (out / name).write_text(json.dumps(res, indent=1) + "\n")
    load = ", ".join(f"{x:.2f}" for x in res["load_before"])
    print(f"{res['submissions']} honest {A} submissions, {res['cores']} cores, load {load}")
    print("                                      wall s    CPU s (kernels included)")
    for label, key, note in [
        ("rlcourse grade --jobs 1", "rlcourse_jobs_1", "(sandboxed)"),
        (f"rlcourse grade (--jobs {res['cores']})", "rlcourse_default_jobs", ""),
        ("rlcourse grade, re-run (all done)", "rlcourse_rerun_nothing_to_do", ""),
        ("nbgrader autograde (serial)", "nbgrader_autograde", "(no sandbox)"),
        ("nbgrader generate_feedback", "nbgrader_feedback", ""),
    ]:
        if key + "_s" not in res:
            continue
        print(f"  {label:34s} {res[key + '_s']:7.1f}  {res[key + '_cpu_s']:7.1f} {note}")
    load = ", ".join(f"{x:.2f}" for x in res["load_after"])
    speedup = res.get("speedup_vs_nbgrader")
    print(
        (f"  speed-up vs nbgrader (with feedback) {speedup:.2f}x; " if speedup else "  ")
        + f"full marks: {res['full_marks']}/{res['submissions']}; "
        f"grades.csv identical for --jobs 1 and default: {res['csv_identical']}; "
        f"load after {load}"
    )
    for diff in res["csv_differences"]:
        print(f"  differs: {diff}")
    for lost in res.get("not_full", []):
        print(f"  not full marks: {lost}")
