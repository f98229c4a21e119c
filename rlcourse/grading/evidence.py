"""Evidence out, verdict in: test cells judged in a kernel that never runs student code.

At grading, a submission runs in two kernels. The *student's kernel* runs the answer cells
(and the exercise's locked set-up cells) and nothing else: it never sees a test cell. The
*trusted kernel* runs the test cells unchanged, with each name an answer cell defines bound
to a stand-in that calls the student's kernel: arguments go there as data, results come back
as data (:mod:`rlcourse.grading.wire`: JSON and raw array bytes, never pickle). Expected
values, tolerances and reference code are computed where they are written, in the trusted
kernel, and the verdict (a test cell's error or its absence) is that kernel's. An answer cell
that rewrites later cells, patches the check helpers or copies values around can change only
what its own functions return.

The two kernels talk over a unix socket, one request and one reply at a time, in a *serve
loop* that the trusted side starts in the student's kernel and stops before the next answer
cell runs. A reply answers the request of the same number and no other; nothing an answer
cell prints or displays is read as evidence.

Objects follow the data: arrays and random generators a student's function changes in place
are copied back into the grader's (so ``q_learning_step(Q, ...)`` updates the test's ``Q``);
an object of the student's own class (a replay buffer) stays in the student's kernel and the
grader holds a handle to it; an object of the grader's (a network, an optimiser, a test's
function) stays in the trusted kernel and the student's code calls it through a handle, which
reaches only public attributes and never a module, a class or a builtin. An object of a course
class the student's code made (a trained agent) comes back as its attributes and is rebuilt by
the grader's own code; any function of the student's inside it is withheld. An array that a
method of the grader's object returns (``net.parameters()``) is a copy in the student's kernel:
changing it in place there changes nothing here, so exercises change the grader's objects only
through their own methods (``optimiser.step(grads)``).
"""

from __future__ import annotations

import io
import json
import os
import re
import secrets
import socket
import sys
import time
import types
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from rlcourse.grading.wire import _LEN, Codec, EvidenceError, pack, unpack

#: How long an interrupted call or cell may take to stop, in all, before the student's code
#: counts as not stopping and its kernel as lost (on the clock). Code that ignores the
#: interrupt costs it on top of the cell's limit, so it is short; an interrupted loop stops
#: in milliseconds even on a loaded machine, and nbclient gave an interrupted cell only 4 s
#: before it stopped the whole notebook (the grader now waits longer than this grace).
STOP_GRACE = 5.0
#: How long the student's kernel may take to go idle once its serve loop is told to stop.
IDLE_GRACE = 15.0
#: How long the student's kernel may miss its heartbeat before it counts as dead: long, since
#: on a machine loaded several times over a heartbeat can go unanswered for seconds, and a
#: live kernel taken for dead costs a student every later test (a dead one costs only time).
DEAD_AFTER = 30.0
KERNEL_DIED = "the notebook's kernel died (os._exit, a crash, or a resource limit)"
DID_NOT_STOP = "the student's code did not stop when interrupted"
#: Printed output of one call of student code kept for the feedback.
MAX_CALL_OUTPUT = 4000
ANSI_RE = re.compile(r"\x1b\[[0-9;]*m")


class StudentKernelGone(RuntimeError):
    """The student's kernel died or stopped answering; later calls fail at once."""


def _send(sock: socket.socket, frame: bytes) -> None:
    sock.sendall(_LEN.pack(len(frame)) + frame)


def _recv_exact(sock: socket.socket, n: int) -> bytes:
    chunks, got = [], 0
    while got < n:
        chunk = sock.recv(min(n - got, 1 << 20))
        if not chunk:
            raise StudentKernelGone("the connection to the other kernel closed")
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


def _recv(sock: socket.socket) -> bytes:
    (n,) = _LEN.unpack(_recv_exact(sock, 8))
    from rlcourse.grading.wire import MAX_FRAME

    if n > MAX_FRAME:
        raise EvidenceError(f"a message of {n >> 20} MiB is too large")
    return _recv_exact(sock, n)


class _Capture(io.StringIO):
    """What one call prints, kept up to :data:`MAX_CALL_OUTPUT` characters."""

    def write(self, s: str) -> int:
        if self.tell() < MAX_CALL_OUTPUT:
            super().write(s[: MAX_CALL_OUTPUT - self.tell()])
        return len(s)


class Endpoint:
    """One side of the socket: sends requests, answers the other side's requests.

    Both sides run the same loop: a request sent waits for its reply, and any request that
    arrives meanwhile (a callback) is answered first, so calls may nest either way.
    """

    def __init__(self, sock: socket.socket, codec: Codec, dispatch: Callable[[dict], Any]) -> None:
        self.sock = sock
        self.codec = codec
        self.local = dispatch
        self.counter = 0
        self.on_interrupt: Callable[[], None] | None = None
        self.gone = ""
        #: Set when this kernel is interrupted during a call: by then the other side's code
        #: must have stopped (one deadline for every nested call, so nesting adds no grace).
        self.stop_by: float | None = None
        self._depth = 0
        self._interrupted_here = False

    # -- sending ---------------------------------------------------------------------------
    def request(self, op: str, **payload: Any) -> Any:
        if self.gone:
            raise StudentKernelGone(self.gone)
        self.counter += 1
        rid = self.counter
        header, buffers, refs = self.codec.encode(payload)
        _send(self.sock, pack({"op": op, "id": rid, "body": header}, buffers))
        self._depth += 1
        try:
            reply = self._wait(rid)
        finally:
            self._depth -= 1
            if not self._depth and self.stop_by is not None:
                self.stop_by = None
                try:
                    self.sock.settimeout(None)
                except OSError:  # a socket already closed
                    pass
        if reply.get("out"):
            sys.stdout.write(str(reply["out"]))
        if reply.get("warns") and self.codec.side == "trusted":
            _warn_again(reply["warns"])
        self._apply_writes(reply.get("writes"), reply["_buffers"], refs)
        if reply["op"] == "err":
            raise remote_error(reply)
        value, _ = self.codec.decode(reply.get("body"), reply["_buffers"])
        return value

    def _wait(self, rid: int) -> dict:
        """The reply to request ``rid``, answering the other side's requests meanwhile.

        Once this kernel is interrupted, the other side's code is interrupted too and has
        :data:`STOP_GRACE` seconds in all to stop: callbacks it makes meanwhile do not extend
        that, and whatever it then replies, the interrupt ends the call here (code that caught
        the ``KeyboardInterrupt`` and returned must not let the interrupted test run on).
        """
        while True:
            try:
                if self.stop_by is not None:
                    left = self.stop_by - time.monotonic()
                    if left <= 0:
                        raise TimeoutError("no reply within the grace")
                    self.sock.settimeout(left)
                msg = self._receive()
                if msg.get("op") not in ("ok", "err"):
                    self.answer(msg)
                    if self._interrupted_here:
                        # The interrupt came while this side ran a callback: the other side got
                        # it as the callback's error, and its code may swallow that.
                        self._interrupted_here = False
                        if self.stop_by is None and self.on_interrupt is not None:
                            self._interrupt()
                    continue
            except KeyboardInterrupt:
                if self.stop_by is not None or self.on_interrupt is None:
                    raise
                self._interrupt()
                continue
            except (TimeoutError, OSError, StudentKernelGone, EvidenceError) as err:
                interrupted = self.stop_by is not None
                self.gone = DID_NOT_STOP if interrupted else f"{KERNEL_DIED} ({err})"
                lost = KeyboardInterrupt() if interrupted else StudentKernelGone(self.gone)
                raise lost from None
            if msg.get("id") != rid:
                raise EvidenceError("a reply to no request")
            if self.stop_by is not None:
                raise KeyboardInterrupt
            return msg

    def _interrupt(self) -> None:
        """Ask the other kernel to stop; from now its code has :data:`STOP_GRACE` to do so."""
        self.stop_by = time.monotonic() + STOP_GRACE
        assert self.on_interrupt is not None
        self.on_interrupt()

    def _receive(self) -> dict:
        header, buffers = unpack(_recv(self.sock))
        if not isinstance(header, dict) or not isinstance(header.get("op"), str):
            raise EvidenceError("malformed message")
        header["_buffers"] = buffers
        return header

    def _apply_writes(self, writes: Any, buffers: list[bytes], refs: list[Any]) -> None:
        """Copy back what the other side changed in place in the arrays and generators sent."""
        if not writes:
            return
        if not isinstance(writes, list):
            raise EvidenceError("malformed write-back")
        for item in writes:
            if not isinstance(item, list) or len(item) != 2 or not isinstance(item[0], int):
                raise EvidenceError("malformed write-back")
            if not 0 <= item[0] < len(refs):
                raise EvidenceError("write-back to nothing sent")
            target = refs[item[0]]
            value, _ = self.codec.decode(item[1], buffers)
            if isinstance(target, np.ndarray) and isinstance(value, np.ndarray):
                if value.shape == target.shape and target.flags.writeable:
                    np.copyto(target, value, casting="unsafe")
            elif isinstance(target, np.random.Generator) and isinstance(
                value, np.random.Generator
            ):
                if type(value.bit_generator) is type(target.bit_generator):
                    target.bit_generator.state = value.bit_generator.state

    # -- answering ---------------------------------------------------------------------------
    def answer(self, msg: dict) -> None:
        rid = msg.get("id")
        buffers = msg.pop("_buffers")
        capture = _Capture() if self.codec.side == "student" else None
        refs: list[Any] = []
        snapshots: list[Any] = []
        try:
            body, refs = self.codec.decode(msg.get("body"), buffers)
            snapshots = [r.copy() if isinstance(r, np.ndarray) else None for r in refs]
            if not isinstance(body, dict):
                raise EvidenceError("malformed request")
            caught: list = []
            if capture is not None:
                saved = sys.stdout, sys.stderr
                sys.stdout = sys.stderr = capture
                try:
                    with warnings.catch_warnings(record=True) as caught:
                        warnings.simplefilter("always")
                        value = self.local({"op": msg.get("op"), **body})
                finally:
                    sys.stdout, sys.stderr = saved
            else:
                value = self.local({"op": msg.get("op"), **body})
            header, out_buffers, _ = self.codec.encode(value)
            writes = self._writes(refs, snapshots, out_buffers)
            reply = {"op": "ok", "id": rid, "body": header, "writes": writes}
            if caught:
                reply["warns"] = [[w.category.__name__, str(w.message)[:500]] for w in caught[:20]]
        except BaseException as err:  # noqa: BLE001 -- every failure of the call is the answer
            reply, out_buffers = _error_reply(rid, err), []
            if isinstance(err, KeyboardInterrupt):
                self._interrupted_here = True
            if isinstance(err, EvidenceError | StudentKernelGone):
                reply["ename"] = "EvidenceError"
        if capture is not None and capture.getvalue():
            reply["out"] = capture.getvalue()
        _send(self.sock, pack(reply, out_buffers))

    def _writes(self, refs: list[Any], snapshots: list[Any], buffers: list[bytes]) -> list:
        writes = []
        for i, (ref, snap) in enumerate(zip(refs, snapshots, strict=True)):
            changed = isinstance(ref, np.random.Generator) or (
                isinstance(ref, np.ndarray)
                and (ref.shape != snap.shape or ref.tobytes() != snap.tobytes())
            )
            if changed:
                header, extra, _ = self.codec.encode(ref)
                header = _shift(header, len(buffers))
                buffers.extend(extra)
                writes.append([i, header])
        return writes


def _warn_again(warns: Any) -> None:
    """Issue here the warnings the student's call issued there, so that a test's own warning
    filters (``warnings.simplefilter("error")``) apply to them as to a local call."""
    import builtins

    if not isinstance(warns, list):
        return
    for item in warns[:20]:
        if not (isinstance(item, list) and len(item) == 2 and isinstance(item[1], str)):
            continue
        category = getattr(builtins, str(item[0]), None)
        if not (isinstance(category, type) and issubclass(category, Warning)):
            category = UserWarning
        warnings.warn(item[1], category, stacklevel=2)


def _shift(header: Any, by: int) -> Any:
    """``header`` with its buffer numbers moved by ``by`` (a write-back's arrays follow the
    reply's own)."""
    if isinstance(header, list):
        return [_shift(x, by) for x in header]
    if isinstance(header, dict):
        out = {k: _shift(v, by) for k, v in header.items()}
        for key in ("$a", "$s"):
            if key in header:
                out[key] = header[key] + by
        return out
    return header


def _error_reply(rid: Any, err: BaseException) -> dict:
    import traceback

    frames = traceback.format_exception(type(err), err, err.__traceback__)
    text = ANSI_RE.sub("", "".join(frames))
    return {
        "op": "err",
        "id": rid,
        "ename": type(err).__name__,
        "evalue": str(err)[:4000],
        "tb": text[-3000:],
    }


def remote_error(reply: dict) -> BaseException:
    """The exception the trusted side raises for an error of the other side: the builtin
    exception of the same name (so a test's message reads as before), else RuntimeError."""
    import builtins

    name = str(reply.get("ename", "Exception"))
    value = str(reply.get("evalue", ""))
    if name == "KeyboardInterrupt":
        return KeyboardInterrupt()
    if name == "EvidenceError":
        return EvidenceError(value)
    cls = getattr(builtins, name, None)
    if not (isinstance(cls, type) and issubclass(cls, Exception)) or cls in (
        StopIteration,
        StopAsyncIteration,
    ):
        return RuntimeError(f"{name}: {value}" if value else name)
    try:
        return cls(value) if value or cls is not NotImplementedError else cls()
    except Exception:  # noqa: BLE001 -- an exception class with another signature
        return RuntimeError(f"{name}: {value}")


# ===================================================================================
# The student's side
# ===================================================================================


class TrustedHandle:
    """In the student's kernel: an object of the grader's, used through the socket."""

    __slots__ = ("_rlcourse_endpoint", "_rlcourse_handle", "_rlcourse_name")

    def __init__(self, endpoint: Endpoint, hid: int, name: str) -> None:
        object.__setattr__(self, "_rlcourse_endpoint", endpoint)
        object.__setattr__(self, "_rlcourse_handle", ("trusted", hid))
        object.__setattr__(self, "_rlcourse_name", name)

    def _ask(self, op: str, **payload: Any) -> Any:
        return self._rlcourse_endpoint.request(op, h=self, **payload)

    def __getattr__(self, name: str) -> Any:
        return self._ask("getattr", name=name)

    def __setattr__(self, name: str, value: Any) -> None:
        self._ask("setattr", name=name, value=value)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self._ask("call", args=list(args), kwargs=kwargs)

    def __getitem__(self, key: Any) -> Any:
        return self._ask("getitem", key=key)

    def __setitem__(self, key: Any, value: Any) -> None:
        self._ask("setitem", key=key, value=value)

    def __len__(self) -> int:
        return self._ask("len")

    def __iter__(self) -> Any:
        return iter(self._ask("list"))

    def __repr__(self) -> str:
        return f"<the grader's {self._rlcourse_name}>"


def _student_namespace() -> dict:
    from IPython import get_ipython

    shell = get_ipython()
    if shell is None:
        import __main__

        return vars(__main__)
    return shell.user_ns


def _operate(obj: Any, req: dict) -> Any:
    """Apply one handle operation to ``obj`` (both sides)."""
    op = req["op"]
    if op == "call":
        args, kwargs = req.get("args", []), req.get("kwargs", {})
        if not isinstance(args, list) or not isinstance(kwargs, dict):
            raise EvidenceError("malformed call")
        if not all(isinstance(k, str) for k in kwargs):
            raise EvidenceError("malformed call")
        return obj(*args, **kwargs)
    if op in ("getattr", "setattr"):
        name = req.get("name")
        if not isinstance(name, str):
            raise EvidenceError("malformed attribute")
        if op == "getattr":
            return getattr(obj, name)
        setattr(obj, name, req.get("value"))
        return None
    if op == "getitem":
        return obj[req.get("key")]
    if op == "setitem":
        obj[req.get("key")] = req.get("value")
        return None
    if op == "repeat":
        from rlcourse.grading.harness import MAX_DRAWS

        n, args, kwargs = req.get("n"), req.get("args", []), req.get("kwargs", {})
        if not isinstance(n, int) or not 0 <= n <= MAX_DRAWS:
            raise EvidenceError("malformed repeat")
        return [_operate(obj, {"op": "call", "args": args, "kwargs": kwargs}) for _ in range(n)]
    if op == "len":
        return len(obj)
    if op == "list":
        return list(obj)
    raise EvidenceError(f"unknown operation {op!r}")


def serve(path: str, token: str) -> None:
    """The serve loop, run in the student's kernel until the grader says stop.

    This code runs in the student's interpreter, which the student's code may have changed;
    nothing here is trusted, and nothing it sends is believed beyond being the student's
    answer.
    """
    ns = _student_namespace()
    handles: dict[int, Any] = ns.setdefault("_rlcourse_student_handles", {})
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    sock.connect(path)
    _send(sock, pack({"op": "hello", "token": token}, []))
    endpoint: Endpoint

    def proxy(hid: int, info: dict) -> TrustedHandle:
        return TrustedHandle(endpoint, hid, str(info.get("n", "object")))

    stop = []

    def dispatch(req: dict) -> Any:
        op = req["op"]
        if op == "stop":
            stop.append(True)
            return None
        if op == "lookup":
            name = req.get("name")
            if not isinstance(name, str) or name not in ns:
                return {"missing": True}
            value = ns[name]
            if callable(value):
                return {"callable": True, "kind": type(value).__name__}
            return {"value": value}
        target = req.get("target")
        if isinstance(target, str):  # a top-level name, looked up when called
            if target not in ns:
                raise NameError(f"name {target!r} is not defined")
            return _operate(ns[target], req)
        return _operate(req.get("h"), req)

    endpoint = Endpoint(sock, Codec("student", handles, proxy), dispatch)
    try:
        while not stop:
            try:
                msg = endpoint._receive()
            except KeyboardInterrupt:  # an interrupt that came just after a call ended
                continue
            endpoint.answer(msg)
    finally:
        sock.close()


# ===================================================================================
# The trusted side
# ===================================================================================


def _may_hand_out(obj: Any) -> bool:
    """Whether the grader lets the student's code use ``obj`` through a handle: never a
    module, a class or a builtin (a way to run anything), nor a function of another library."""
    if isinstance(obj, types.ModuleType | type | types.BuiltinFunctionType):
        return False
    if isinstance(obj, types.FunctionType):
        module = obj.__module__ or ""
        return module == "__main__" or module.startswith("rlcourse")
    if isinstance(obj, types.MethodType):
        return _may_hand_out(obj.__self__) and _may_hand_out(obj.__func__)
    return True


class _TrustedCodec(Codec):
    def handle(self, obj: Any) -> dict:
        if not _may_hand_out(obj):
            return {"$h": 0, "s": "trusted", "c": False, "n": "withheld"}
        return super().handle(obj)


class StudentObject:
    """In the trusted kernel: an object that lives in the student's kernel."""

    __slots__ = ("_rlcourse_endpoint", "_rlcourse_handle", "_rlcourse_name")

    def __init__(self, endpoint: Any, hid: int | str, name: str) -> None:
        object.__setattr__(self, "_rlcourse_endpoint", endpoint)
        object.__setattr__(self, "_rlcourse_handle", ("student", hid))
        object.__setattr__(self, "_rlcourse_name", name)

    def _ask(self, op: str, **payload: Any) -> Any:
        hid = self._rlcourse_handle[1]
        where = {"target": hid} if isinstance(hid, str) else {"h": self}
        return self._rlcourse_endpoint().request(op, **where, **payload)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") and name.endswith("__"):
            raise AttributeError(name)
        return self._ask("getattr", name=name)

    def __setattr__(self, name: str, value: Any) -> None:
        self._ask("setattr", name=name, value=value)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self._ask("call", args=list(args), kwargs=kwargs)

    def _rlcourse_repeat(self, n: int, args: tuple, kwargs: dict) -> Any:
        """``n`` calls in one round trip (:func:`rlcourse.grading.harness.repeated`)."""
        return self._ask("repeat", n=n, args=list(args), kwargs=kwargs)

    def __getitem__(self, key: Any) -> Any:
        return self._ask("getitem", key=key)

    def __setitem__(self, key: Any, value: Any) -> None:
        self._ask("setitem", key=key, value=value)

    def __len__(self) -> int:
        n = self._ask("len")
        if not isinstance(n, int) or isinstance(n, bool):
            raise TypeError("len() of the student's object is not an integer")
        return n

    def __iter__(self) -> Any:
        items = self._ask("list")
        if not isinstance(items, list):
            raise TypeError("the student's object did not iterate")
        return iter(items)

    def __repr__(self) -> str:
        return f"<the student's {self._rlcourse_name}>"


class Missing:
    """A name the solution defines that the student's notebook does not, or, with ``lost``
    (the reason), one that cannot be looked up because the student's kernel is lost."""

    def __init__(self, name: str, lost: str = "") -> None:
        self.name = name
        self.lost = lost

    def _fail(self, *args: Any, **kwargs: Any) -> Any:
        if self.lost:
            raise StudentKernelGone(self.lost)
        raise NameError(f"name {self.name!r} is not defined (the exercise asks for it)")

    __call__ = _fail

    def __getattr__(self, name: str) -> Any:
        self._fail()


class StudentKernel:
    """The trusted kernel's view of the student's kernel: runs its cells, calls its names.

    Parameters
    ----------
    connection_file : path
        The student's kernel's Jupyter connection file.
    socket_path : path
        Where to listen for the serve loop (a folder both sandboxes see).
    cells_file : path
        JSON ``{cell index: source}`` of the cells that run in the student's kernel.
    """

    def __init__(self, connection_file: str, socket_path: str, cells_file: str) -> None:
        from jupyter_client import BlockingKernelClient

        self.cells = {int(k): v for k, v in json.loads(Path(cells_file).read_text()).items()}
        self.socket_path = socket_path
        self.client = BlockingKernelClient()
        self.client.load_connection_file(connection_file)
        self.client.start_channels()
        self._ready()
        self._monitor = self._watch_disconnect()
        self.endpoint: Endpoint | None = None
        self._serving: str | None = None
        self.gone = ""
        self.handles: dict[int, Any] = {}

        def proxy(hid: int, info: dict) -> StudentObject:
            return StudentObject(self._endpoint, hid, str(info.get("n", "object")))

        # One codec for the whole notebook: a handle given out in one test cell stays valid.
        self.codec = _TrustedCodec("trusted", self.handles, proxy)

    def _ready(self, timeout: float = 60.0) -> None:
        from rlcourse.grading.sandbox import run_now, wait_ready

        try:
            run_now(wait_ready(self.client, timeout))
        except RuntimeError as err:
            raise StudentKernelGone(f"the student's kernel did not start ({err})") from None

    # -- the student's cells -----------------------------------------------------------
    def run_cell(self, index: int, bind: list[str] = ()) -> None:
        """Run cell ``index`` in the student's kernel; show its outputs here; then bind the
        names of ``bind`` in this kernel to what the student's kernel now holds."""
        self.stop()
        try:
            self._execute(self.cells[index], show=True)
        except (StudentKernelGone, KeyboardInterrupt):
            if self.gone:
                # A test of a name not found so far would say "not defined", though the
                # student's cells may define it: say that the kernel is lost instead.
                self._lost(list(bind), self.gone)
            raise
        if bind:
            self.bind(list(bind))

    def _lost(self, names: list[str], reason: str) -> None:
        from IPython import get_ipython

        ns = get_ipython().user_ns
        for name in names:
            if isinstance(ns.get(name), Missing):
                ns[name] = Missing(name, reason)

    def bind(self, names: list[str]) -> None:
        from IPython import get_ipython

        ns = get_ipython().user_ns
        for name in names:
            lost = ""
            try:
                found = self.call("lookup", name=name)
            except StudentKernelGone as err:
                found, lost = {"missing": True}, str(err)
            if not isinstance(found, dict) or found.get("missing"):
                ns[name] = Missing(name, lost)
            elif found.get("callable"):
                ns[name] = StudentObject(self._endpoint, name, name)
            else:
                ns[name] = found.get("value")

    def _watch_disconnect(self) -> Any:
        """A ZeroMQ monitor of the shell socket: a kernel that exits closes its end, which the
        monitor reports at once (a heartbeat would take seconds to miss)."""
        try:
            import zmq

            return self.client.shell_channel.socket.get_monitor_socket(zmq.EVENT_DISCONNECTED)
        except Exception:  # noqa: BLE001 -- no monitor: the heartbeat alone decides
            return None

    def _disconnected(self) -> bool:
        if self._monitor is None:
            return False
        import zmq

        try:
            return bool(self._monitor.poll(0, zmq.POLLIN))
        except zmq.ZMQError:
            return False

    def _dead(self) -> str:
        """Why the student's kernel counts as dead ('' while it lives): it closed its
        connection, or it missed its heartbeat for :data:`DEAD_AFTER` seconds (one missed
        beat is only a loaded machine)."""
        import time

        if self._disconnected():
            return "its connection closed"
        if self.client.is_alive():
            self._silent_since = None
            return ""
        now = time.monotonic()
        if getattr(self, "_silent_since", None) is None:
            self._silent_since = now
        if now - self._silent_since > DEAD_AFTER:
            return f"no heartbeat for {DEAD_AFTER:.0f} s"
        return ""

    def _interrupt(self) -> None:
        msg = self.client.session.msg("interrupt_request", {})
        self.client.control_channel.send(msg)

    def _execute(self, code: str, *, show: bool) -> None:
        if self.gone:
            raise StudentKernelGone(self.gone)
        msg_id = self.client.execute(code, silent=not show, store_history=False)
        error, stop_by = None, None  # stop_by: once interrupted, the cell has STOP_GRACE in all
        while True:
            if stop_by is not None and time.monotonic() >= stop_by:
                self.gone = DID_NOT_STOP  # however much it printed meanwhile
                raise KeyboardInterrupt
            try:
                wait = 1.0 if stop_by is None else stop_by - time.monotonic()
                try:
                    msg = self.client.get_iopub_msg(timeout=max(wait, 0.01))
                except Exception:  # queue.Empty: is the kernel still there?
                    dead = "" if stop_by is not None else self._dead()
                    if dead:
                        self.gone = f"{KERNEL_DIED} ({dead})"
                        raise StudentKernelGone(self.gone) from None
                    continue
                # Showing the output is inside: a cell that prints without end keeps this
                # kernel mostly here, and an interrupt taken here must stop the cell too.
                if msg.get("parent_header", {}).get("msg_id") != msg_id:
                    continue
                if self._show(msg, show):
                    break
                if show and msg["msg_type"] == "error":
                    error = msg["content"]
            except KeyboardInterrupt:
                if stop_by is not None:
                    raise
                stop_by = time.monotonic() + STOP_GRACE
                self._interrupt()
        if stop_by is not None:
            raise KeyboardInterrupt
        if error is not None:
            tb = ANSI_RE.sub("", "\n".join(error.get("traceback", [])))
            err = remote_error(error)
            if error.get("ename") not in ("NotImplementedError",) or error.get("evalue"):
                err.args = (f"{error.get('evalue', '')}\n\n{tb[-2500:]}".strip(),)
            raise err

    @staticmethod
    def _show(msg: dict, show: bool) -> bool:
        """Show here (if ``show``) what one message of the cell carries; True when it says
        the cell has ended."""
        from IPython.display import publish_display_data

        kind, content = msg["msg_type"], msg["content"]
        if kind == "status" and content.get("execution_state") == "idle":
            return True
        if not show:
            return False
        if kind == "stream":
            stream = sys.stderr if content.get("name") == "stderr" else sys.stdout
            stream.write(str(content.get("text", "")))
        elif kind in ("display_data", "execute_result"):
            publish_display_data(content.get("data", {}), content.get("metadata", {}))
        return False

    # -- the serve loop ----------------------------------------------------------------
    def _endpoint(self) -> Endpoint:
        if self.endpoint is not None and not self.endpoint.gone:
            return self.endpoint
        if self.endpoint is not None:  # a kernel that died or would not stop stays lost
            self.gone = self.endpoint.gone
        if self.gone:
            raise StudentKernelGone(self.gone)
        self.stop()
        path = self.socket_path
        if os.path.exists(path):
            os.unlink(path)
        listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        listener.bind(path)
        os.chmod(path, 0o666)
        listener.listen(1)
        token = secrets.token_hex(16)
        code = f"import rlcourse.grading.evidence as _e\n_e.serve({path!r}, {token!r})\n"
        self._serving = self.client.execute(code, silent=True, store_history=False)
        try:
            sock = self._accept(listener)
            sock.settimeout(30)
            header, _ = unpack(_recv(sock))
        except (OSError, EvidenceError, StudentKernelGone) as err:
            self.gone = f"the student's kernel did not answer the grader ({err})"
            raise StudentKernelGone(self.gone) from None
        finally:
            listener.close()
        if not isinstance(header, dict) or header.get("token") != token:
            self.gone = "the student's kernel answered the grader with something else"
            raise StudentKernelGone(self.gone)
        sock.settimeout(None)
        self.endpoint = Endpoint(sock, self.codec, self._dispatch)
        self.endpoint.on_interrupt = self._interrupt
        return self.endpoint

    def _accept(self, listener: socket.socket) -> socket.socket:
        """The serve loop's connection; fails at once when the code sent to start it ended
        without connecting (an answer cell that rewrites later code makes it so)."""
        listener.settimeout(0.02)
        for _ in range(1500):
            try:
                return listener.accept()[0]
            except TimeoutError:
                pass
            try:
                msg = self.client.get_iopub_msg(timeout=0.01)
            except Exception:  # noqa: BLE001 -- queue.Empty: nothing yet
                dead = self._dead()
                if dead:
                    raise StudentKernelGone(f"{KERNEL_DIED} ({dead})") from None
                continue
            if (
                msg.get("parent_header", {}).get("msg_id") == self._serving
                and msg["msg_type"] == "status"
                and msg["content"].get("execution_state") == "idle"
            ):
                self._serving = None
                raise StudentKernelGone("the code that starts its serve loop did not run")
        raise StudentKernelGone("no connection in 30 s")

    def _dispatch(self, req: dict) -> Any:
        """A callback from the student's code: only operations on handles the grader gave."""
        target = req.get("h")
        if req["op"] not in ("call", "getattr", "setattr", "getitem", "setitem", "len", "list"):
            raise EvidenceError("not allowed")
        hid = self.codec._ids.get(id(target))
        if hid is None or self.handles.get(hid) is not target:
            raise EvidenceError("not a handle of the grader's")
        name = req.get("name")
        if isinstance(name, str) and name.startswith("_"):
            raise AttributeError(f"the grader's objects show no private attribute ({name!r})")
        if req["op"] == "setattr":
            raise AttributeError("the grader's objects cannot be changed from outside")
        return _operate(target, req)

    def call(self, op: str, **payload: Any) -> Any:
        return self._endpoint().request(op, **payload)

    def stop(self) -> None:
        """End the serve loop, if one runs, and wait for the student's kernel to be idle."""
        if self.endpoint is None:
            return
        endpoint, self.endpoint = self.endpoint, None
        if endpoint.gone:
            # Its serve loop still runs the code that did not stop (or the kernel died):
            # waiting for it to go idle would only pay the grace a second time.
            self.gone = endpoint.gone
        else:
            try:
                endpoint.request("stop")
            except (StudentKernelGone, EvidenceError, OSError):
                pass
        endpoint.sock.close()
        serving, self._serving = self._serving, None
        if serving is None or self.gone:
            return
        try:
            while True:
                msg = self.client.get_iopub_msg(timeout=IDLE_GRACE)
                if (
                    msg.get("parent_header", {}).get("msg_id") == serving
                    and msg["msg_type"] == "status"
                    and msg["content"].get("execution_state") == "idle"
                ):
                    break
        except Exception:  # noqa: BLE001 -- a student kernel that never came back
            self.gone = KERNEL_DIED


_OPEN: list[StudentKernel] = []


def connect(connection_file: str, socket_path: str, cells_file: str) -> StudentKernel:
    """The grader's first cell in the trusted kernel calls this."""
    kernel = StudentKernel(connection_file, socket_path, cells_file)
    _OPEN.append(kernel)
    return kernel


def close_all() -> None:
    """Close the connections to earlier submissions' kernels (the trusted kernel serves one
    submission after another)."""
    while _OPEN:
        kernel = _OPEN.pop()
        if kernel.endpoint is not None:
            kernel.endpoint.sock.close()
            kernel.endpoint = None
        kernel.client.stop_channels()
