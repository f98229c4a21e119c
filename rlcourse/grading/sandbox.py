"""Kernels that run student code where it cannot reach the grader: isolation by the OS.

A graded notebook's kernel runs inside `bubblewrap`_ (Linux namespaces):

- **Files**: the kernel sees an allow-list, not the machine: ``/usr`` and ``/etc`` read-only,
  this Python and its venv read-only, the ``rlcourse`` package read-only, an empty ``/tmp``
  and its own scratch folder. The course folder (``solutions/``, the release, the
  gradebook), other submissions, feedback and ``$HOME`` are simply not there.
  debugpy's folder is an empty read-only mount: ipykernel then starts without a debugger.
- **User**: when the grader is root, the kernel drops to an unprivileged uid of its own
  (one per parallel slot, so limits and signals never reach another slot's kernel).
- **Network**: a new, empty network namespace. The grader talks to the kernel over unix
  sockets in the scratch folder (ZeroMQ ``ipc`` transport), which crosses it.
- **Processes**: a new pid namespace; when the kernel ends, or the grader dies
  (``--die-with-parent``), every process the student started ends with it.
- **Limits** (``prlimit``): CPU seconds, address space, processes, file size, open files;
  the scratch ``/tmp`` is a size-bounded tmpfs.

Nothing here runs inside the student's interpreter, so nothing here can be patched by it.
ipykernel's parent poller is switched off (``parent_handle=1``): in a pid namespace the
kernel's parent looks like pid 1, which the poller takes for an orphaned kernel.

.. _bubblewrap: https://github.com/containers/bubblewrap
"""

from __future__ import annotations

import functools
import importlib.util
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from queue import Empty
from typing import Any

from jupyter_client.asynchronous import AsyncKernelClient
from jupyter_client.manager import AsyncKernelManager
from traitlets import Bool, Dict, Integer, Type, Unicode

import rlcourse
from rlcourse.grading.errors import UserError

#: First uid of the unprivileged users kernels run as when the grader is root.
UID_BASE = 61000
SYSTEM_DIRS = ("/usr", "/etc", "/opt/conda")
SYMLINK_DIRS = ("/bin", "/sbin", "/lib", "/lib32", "/lib64", "/libx32")
HOW_TO_ENABLE = (
    "install bubblewrap (Debian/Ubuntu: apt-get install bubblewrap) and allow user "
    "namespaces (sysctl kernel.unprivileged_userns_clone=1 where that setting exists)"
)


@dataclass(frozen=True)
class Limits:
    """Resource limits of one kernel (its student processes included)."""

    cpu_seconds: int = 240
    memory_bytes: int = 4 << 30
    processes: int = 64
    file_bytes: int = 64 << 20
    open_files: int = 256
    tmp_bytes: int = 256 << 20

    @classmethod
    def for_notebook(cls, notebook_timeout: int) -> Limits:
        """Limits that leave a notebook its whole wall-clock budget (plus start-up)."""
        return cls(cpu_seconds=int(notebook_timeout * 1.5) + 30)


@dataclass(frozen=True)
class Isolation:
    """Which isolation the grader uses: ``"bwrap"`` or ``"none"``."""

    mode: str
    detail: str

    @property
    def isolated(self) -> bool:
        return self.mode == "bwrap"

    def describe(self) -> str:
        if self.isolated:
            return f"isolation: bubblewrap sandbox ({self.detail})"
        return (
            "WARNING: isolation: NONE. Student code runs with the grader's rights and can read "
            "hidden tests and rewrite the gradebook. To isolate, " + HOW_TO_ENABLE
        )


def _bwrap() -> str | None:
    return shutil.which("bwrap")


@functools.cache
def _bwrap_works() -> str:
    """'' if a trial sandbox runs, else why not."""
    exe = _bwrap()
    if exe is None:
        return "bwrap is not installed"
    trial = [exe, "--unshare-net", "--unshare-pid", "--die-with-parent", "--ro-bind", "/", "/"]
    try:
        proc = subprocess.run(
            [*trial, "--proc", "/proc", "--dev", "/dev", "true"],
            capture_output=True,
            text=True,
            timeout=20,
        )
    except (OSError, subprocess.TimeoutExpired) as err:
        return f"bwrap did not run: {err}"
    if proc.returncode != 0:
        return "bwrap cannot create namespaces here: " + (proc.stderr.strip() or "failed")
    return ""


def choose_isolation(requested: str = "auto") -> Isolation:
    """The isolation for this run. ``"auto"`` and ``"bwrap"`` refuse to run without it;
    ``"none"`` is an explicit, loudly reported opt-out."""
    if requested == "none":
        return Isolation("none", "requested with --isolation none")
    if requested not in ("auto", "bwrap"):
        raise UserError(f"unknown isolation {requested!r}: use auto, bwrap or none")
    why = _bwrap_works()
    if why:
        raise UserError(
            f"cannot isolate student code ({why}); {HOW_TO_ENABLE}, or pass --isolation none "
            "to grade without isolation on a machine you trust the submissions on"
        )
    user = "separate uid per kernel" if os.geteuid() == 0 else "user namespace"
    return Isolation("bwrap", f"no network, own pid namespace, {user}, rlimits")


def _parents(path: Path) -> list[Path]:
    return [p for p in reversed(path.parents) if p != Path("/")]


def bwrap_command(
    command: list[str],
    *,
    scratch: Path,
    uid: int | None,
    limits: Limits,
    shared: Path | None = None,
    package_copy: Path | None = None,
) -> list[str]:
    """``command`` wrapped in a bubblewrap sandbox whose only writable place is ``scratch``
    (and ``shared``: the student's kernel's folder, which the trusted kernel reaches).
    ``package_copy`` is bound where the ``rlcourse`` package is (the copy a graded student's
    kernel gets, :mod:`rlcourse.grading.own_work`)."""
    exe = _bwrap()
    if exe is None:
        raise UserError("bwrap is not installed; " + HOW_TO_ENABLE)
    args = [exe, "--unshare-net", "--unshare-pid", "--unshare-ipc", "--unshare-uts"]
    args += ["--die-with-parent", "--hostname", "sandbox", "--clearenv"]
    for d in SYSTEM_DIRS:
        if Path(d).is_dir():
            args += ["--ro-bind", d, d]
    for d in SYMLINK_DIRS:
        p = Path(d)
        if p.is_symlink():
            args += ["--symlink", os.readlink(p), d]
        elif p.is_dir():
            args += ["--ro-bind", d, d]
    args += ["--proc", "/proc", "--dev", "/dev"]
    args += ["--perms", "1777", "--size", str(limits.tmp_bytes), "--tmpfs", "/tmp"]
    package = Path(rlcourse.__file__).resolve().parent
    readable = {Path(sys.base_prefix).resolve(), Path(sys.prefix).resolve(), package}
    made: set[Path] = {Path("/tmp")}
    writable = [scratch] if shared is None else [scratch, shared]
    for path in sorted(readable) + writable:
        for parent in _parents(path):
            if parent not in made and not any(parent == r for r in readable):
                args += ["--perms", "0755", "--dir", str(parent)]
                made.add(parent)
        if path in writable:
            args += ["--bind", str(path), str(path)]
        elif path == package and package_copy is not None:
            args += ["--ro-bind", str(package_copy), str(path)]
        else:
            args += ["--ro-bind", str(path), str(path)]
    debugger = _debugger_dir()
    if debugger is not None and any(debugger.is_relative_to(r) for r in readable):
        # ipykernel loads debugpy at start when it finds it: a fifth of the kernel's start-up
        # CPU, for a debugger a graded kernel has no use for. An empty read-only folder hides it.
        args += ["--tmpfs", str(debugger), "--remount-ro", str(debugger)]
    work = scratch / "work"
    # The working folder is a size-bounded tmpfs, not the host's disk.
    args += ["--perms", "1777", "--size", str(limits.tmp_bytes), "--tmpfs", str(work)]
    env = {
        "PATH": f"{Path(sys.executable).parent}:/usr/local/bin:/usr/bin:/bin",
        "HOME": str(work),
        "IPYTHONDIR": str(work / ".ipython"),
        "MPLCONFIGDIR": str(work / ".matplotlib"),
        "MPLBACKEND": "agg",
        "LANG": "C.UTF-8",
        "PYTHONDONTWRITEBYTECODE": "1",
        "PYDEVD_DISABLE_FILE_VALIDATION": "1",
        # One thread per library: the limits and the other slots' kernels stay fair.
        "OMP_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
    }
    for key, value in env.items():
        args += ["--setenv", key, value]
    args += ["--chdir", str(work), "--"]
    if uid is not None:
        args += ["setpriv", f"--reuid={uid}", f"--regid={uid}", "--clear-groups"]
        args += ["--no-new-privs", "--"]
    args += [
        "prlimit",
        f"--cpu={limits.cpu_seconds}",
        f"--as={limits.memory_bytes}",
        f"--fsize={limits.file_bytes}",
        f"--nofile={limits.open_files}",
        "--core=0",
    ]
    if uid is not None:  # RLIMIT_NPROC counts per uid: only meaningful with a uid of its own
        args.append(f"--nproc={limits.processes}")
    return [*args, "--", *command]


@functools.cache
def _debugger_dir() -> Path | None:
    """Where debugpy is installed (found without importing it), if it is."""
    spec = importlib.util.find_spec("debugpy")
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(next(iter(spec.submodule_search_locations))).resolve()


def prepare_scratch(scratch: Path, uid: int | None) -> None:
    """Create ``scratch/work`` (the kernel's home and working folder) owned by ``uid``."""
    work = scratch / "work"
    work.mkdir(parents=True, exist_ok=True)
    if uid is not None:
        for path in (scratch, work):
            os.chown(path, uid, uid)
            path.chmod(0o700)


UID_COUNT = 1000
_held: dict[int, int] = {}


def acquire_uid(*, fresh: bool = False) -> int | None:
    """A uid of :data:`UID_BASE` + 0..999 that no other grading process on this machine holds
    (``None`` unless we are root). It stays ours until this process ends: concurrent grading
    runs never share a uid, so their process limits and signals stay apart."""
    if os.geteuid() != 0:
        return None
    import fcntl

    if fresh:  # a forked worker: the uids its parent holds are not its own
        for fd in _held.values():
            os.close(fd)
        _held.clear()
    elif _held:
        return next(iter(_held))

    for uid in range(UID_BASE, UID_BASE + UID_COUNT):
        fd = os.open(f"/tmp/.rlcourse-uid-{uid}.lock", os.O_CREAT | os.O_RDWR, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        _held[uid] = fd
        return uid
    raise UserError("no free sandbox uid (1000 grading kernels at once?)")


async def wait_ready(client: Any, timeout: float | None = 60.0, alive: Any = None) -> dict:
    """Wait until the kernel of ``client`` answers and its IOPub messages reach ``client``;
    return its ``kernel_info`` reply.

    jupyter_client's own ``wait_for_ready`` ends by reading IOPub until nothing has come for
    0.2 s: a fifth of a second per kernel in which a grading core stands idle. This stops at
    the ``idle`` that follows the kernel's answer to the last request sent (IOPub is ordered,
    so none of ours is left on it, and that ``idle`` proves the subscription is live). A reply
    to any request sent so far counts as the kernel's answer: a kernel slow to give its first
    reply would otherwise keep every later reply one request behind, and the wait would never
    end (a loaded machine did that to the first submission of a batch).

    ``client`` may be asynchronous or blocking (then nothing here suspends; see
    :func:`run_now`). ``alive``, when given, is asked after each unanswered request, so a
    kernel that exits while it starts is reported at once rather than after ``timeout``.
    """
    from jupyter_core.utils import ensure_async

    deadline = time.monotonic() + (float("inf") if timeout is None else timeout)
    sent: set[str] = set()
    while time.monotonic() < deadline:
        last = client.kernel_info()
        sent.add(last)
        try:
            reply = await ensure_async(client.get_shell_msg(timeout=1))
        except Empty:
            if alive is not None and not await ensure_async(alive()):
                raise RuntimeError("the kernel exited before it answered") from None
            continue
        if reply.get("parent_header", {}).get("msg_id") not in sent:
            continue
        try:  # to the idle of the last request: IOPub is then drained of all of ours
            while not _idle_after(await ensure_async(client.get_iopub_msg(timeout=0.2)), {last}):
                pass
        except Empty:  # IOPub not connected yet: ask again
            continue
        return reply
    raise RuntimeError(f"the kernel did not answer in {timeout:.0f} s")


def run_now(coro: Any) -> Any:
    """The result of a coroutine that never suspends (each ``await`` in it is on a blocking
    client's plain result), without an event loop: a cell of the trusted kernel already runs
    inside one."""
    try:
        coro.send(None)
    except StopIteration as done:
        return done.value
    coro.close()
    raise RuntimeError("a wait on a blocking client suspended")


class SandboxKernelClient(AsyncKernelClient):
    """jupyter_client's async client, ready without an idle wait (see :func:`wait_ready`).
    nbclient ignores IOPub messages of other requests, so what a cell records is unchanged."""

    async def wait_for_ready(self, timeout: float | None = None) -> None:  # type: ignore[override]
        self._handle_kernel_info_reply(await wait_ready(self, timeout, self._async_is_alive))


def _idle_after(msg: dict, requests: set[str]) -> bool:
    """Is ``msg`` the kernel's status ``idle`` after one of ``requests``?"""
    return (
        msg.get("msg_type") == "status"
        and msg.get("content", {}).get("execution_state") == "idle"
        and msg.get("parent_header", {}).get("msg_id") in requests
    )


def _prctl() -> Any:
    try:
        import ctypes

        return ctypes.CDLL("libc.so.6", use_errno=True).prctl
    except (OSError, AttributeError):
        return None


#: libc's prctl, found before any fork (the child of a fork may not load a library).
_PRCTL = _prctl()
PR_SET_PDEATHSIG = 1


def _die_with(parent: int) -> Any:
    """A ``preexec_fn``: the kernel's launcher is killed when the grader's process dies.

    bubblewrap's ``--die-with-parent`` asks for the same, but only once bwrap runs: a grader
    killed between the fork and that moment left the sandbox running for ever (seen when a
    grading run was killed with ``kill -9`` on a loaded machine). Set before ``exec``, and
    checked against the parent's pid, no such moment is left.
    """

    def hook() -> None:
        if _PRCTL is not None:
            _PRCTL(PR_SET_PDEATHSIG, signal.SIGKILL)
        if os.getppid() != parent:
            os._exit(1)

    return hook


class SandboxKernelManager(AsyncKernelManager):
    """An ipykernel started inside :func:`bwrap_command`, reached over unix sockets.

    ``scratch`` is the kernel's only writable folder; the connection file and its sockets
    live there too. Interrupts go as messages (the kernel's process group is behind the
    sandbox's init process), and the kernel's stderr goes to ``scratch/kernel.log``.
    """

    scratch = Unicode("", help="The kernel's own folder (must exist).").tag(config=True)
    uid = Integer(-1, help="Unprivileged uid for the kernel; -1 keeps the grader's.").tag(
        config=True
    )
    limits = Dict({}, help="Limits fields (see rlcourse.grading.sandbox.Limits).").tag(config=True)
    isolated = Bool(True, help="False runs a plain kernel (isolation: none).").tag(config=True)
    shared = Unicode(
        "",
        help="A second writable folder (the trusted kernel's view of the "
        "student's kernel's folder).",
    ).tag(config=True)
    package_copy = Unicode(
        "", help="A copy of the package to bind in its place (see rlcourse.grading.own_work)."
    ).tag(config=True)
    client_factory = Type(SandboxKernelClient, klass=AsyncKernelClient)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.kernel_name = "python3"
        if self.scratch:
            self.connection_file = str(Path(self.scratch) / "kernel.json")
        if self.isolated and self.scratch:
            self.transport = "ipc"
            self.ip = str(Path(self.scratch) / "k")

    @property
    def kernel_spec(self):  # noqa: ANN201 -- jupyter_client's KernelSpec
        spec = AsyncKernelManager.kernel_spec.fget(self)
        if spec is not None:
            spec.argv = [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"]
            spec.interrupt_mode = "message"
            spec.env = {}
        return spec

    def format_kernel_cmd(self, extra_arguments: list[str] | None = None) -> list[str]:
        cmd = super().format_kernel_cmd(extra_arguments)
        cmd = [*cmd, "--IPKernelApp.parent_handle=1"]
        if not self.isolated:
            return cmd
        uid = None if self.uid < 0 else self.uid
        shared = Path(self.shared) if self.shared else None
        copy = Path(self.package_copy) if self.package_copy else None
        return bwrap_command(
            cmd,
            scratch=Path(self.scratch),
            uid=uid,
            limits=Limits(**self.limits),
            shared=shared,
            package_copy=copy,
        )

    def lock_scratch(self) -> None:
        """Once the kernel has made its sockets, take its write access to the scratch folder
        (which is on the host's disk); its working folder is a bounded tmpfs."""
        if self.isolated and self.uid >= 0 and self.scratch:
            os.chown(self.scratch, 0, 0)
            Path(self.scratch).chmod(0o755)

    async def _async_wait(self, pollinterval: float = 0.01) -> None:
        """Wait for a killed kernel to be gone, asking every 10 ms: upstream asks every 100 ms,
        a sleep of up to 0.1 s per submission that leaves a core idle."""
        await super()._async_wait(pollinterval=pollinterval)

    async def _async_launch_kernel(self, kernel_cmd: list[str], **kw: Any) -> None:
        if not self.scratch:
            await super()._async_launch_kernel(kernel_cmd, **kw)
            return
        if self.isolated and self.uid >= 0:
            os.chown(self.connection_file, self.uid, self.uid)
        kw["stdout"] = subprocess.DEVNULL
        kw["cwd"] = self.scratch
        kw["preexec_fn"] = _die_with(os.getpid())
        with open(Path(self.scratch) / "kernel.log", "ab") as log:
            kw["stderr"] = log
            await super()._async_launch_kernel(kernel_cmd, **kw)


class TrustedKernelManager(SandboxKernelManager):
    """The kernel that runs the test cells and decides the scores: never any student code
    (see :mod:`rlcourse.grading.evidence`). It is sandboxed too (no network, no course
    folder), and reaches the student's kernel through ``shared``, that kernel's folder."""
