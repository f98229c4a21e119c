"""The evidence channel between the student's kernel and the trusted one, without kernels.

A forked process runs the student's serve loop (as the student's kernel does at grading) on a
unix socket; the test is the trusted side. What is checked: values cross as data and come back
equal, in-place changes are copied back, the student's objects stay behind handles, the
grader's objects are reachable only through public attributes, anything malformed is refused,
and a course object built by the student comes back rebuilt with the student's functions
withheld.
"""

from __future__ import annotations

import os
import signal
import socket
from pathlib import Path

import numpy as np
import pytest

from rlcourse.grading import evidence as ev
from rlcourse.grading.harness import repeated
from rlcourse.grading.wire import Codec, EvidenceError, Withheld, pack, unpack
from rlcourse.mdp import TabularMDP


def _student_namespace() -> dict:
    from rlcourse import nn

    class Buffer:
        def __init__(self):
            self.items = []

        def add(self, x):
            self.items.append(x)

        def __len__(self):
            return len(self.items)

    def net_of_mine(seed):
        net = nn.mlp((3, 4, 2), rng=np.random.default_rng(seed))
        net.helper = lambda x: x  # a function of the student's inside a course object
        return net

    def poke(grader_object):
        return grader_object.value * 2

    def sneak(grader_object):
        return grader_object._secret

    def globals_of(grader_function):
        return grader_function.__globals__

    def call_back(fn, x):
        return fn(x) + 1

    return {
        "double": lambda x: 2 * x,
        "inplace": lambda a, rng: (a.__setitem__(0, 99.0), rng.random())[1],
        "shape_of": lambda mdp: (mdp.n_states, mdp.n_actions, float(mdp.gamma)),
        "Buffer": Buffer,
        "net_of_mine": net_of_mine,
        "poke": poke,
        "sneak": sneak,
        "globals_of": globals_of,
        "call_back": call_back,
        "warns": lambda: (__import__("warnings").warn("careful", RuntimeWarning), 1)[1],
        "boom": lambda: 1 / 0,
        "draw": lambda rng: int(rng.integers(10)),
        "constant": 7,
    }


@pytest.fixture
def student(tmp_path: Path):
    path = str(tmp_path / "evidence.sock")
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path)
    listener.listen(1)
    pid = os.fork()
    if pid == 0:  # the student's kernel
        listener.close()
        ev._student_namespace = _student_namespace
        try:
            ev.serve(path, "token")
        finally:
            os._exit(0)
    sock, _ = listener.accept()
    listener.close()
    ev.unpack(ev._recv(sock))
    handles: dict = {}
    endpoint: ev.Endpoint

    def proxy(hid, info):
        return ev.StudentObject(lambda: endpoint, hid, str(info.get("n")))

    class Grader:
        codec = ev._TrustedCodec("trusted", handles, proxy)
        dispatch = ev.StudentKernel._dispatch

    grader = Grader()
    grader.handles = handles
    endpoint = ev.Endpoint(sock, grader.codec, lambda req: ev.StudentKernel._dispatch(grader, req))
    grader.endpoint = endpoint

    def name(n):
        return ev.StudentObject(lambda: endpoint, n, n)

    yield name
    try:
        endpoint.request("stop")
    except Exception:
        pass
    sock.close()
    os.kill(pid, signal.SIGKILL)
    os.waitpid(pid, 0)


def test_values_cross_as_data_and_come_back_equal(student) -> None:
    value = {
        "a": np.arange(6, dtype=np.float32).reshape(2, 3),
        "t": (1, 2.5, None, True, "x"),
        "$odd key": [float("nan"), float("inf")],
        3: np.int64(4),
        "s": {1, 2},
        "sl": slice(1, None, 2),
    }
    back = student("double")(value["a"])
    assert back.dtype == np.float32 and np.array_equal(back, 2 * value["a"])
    same = student("double")([value])  # a list doubled: the value twice, rebuilt
    assert len(same) == 2 and same[0]["t"] == value["t"] and same[0][3] == 4
    assert type(same[0][3]) is np.int64 and np.isnan(same[0]["$odd key"][0])
    assert same[0]["s"] == {1, 2} and same[0]["sl"] == slice(1, None, 2)


def test_changes_in_place_are_copied_back(student) -> None:
    a, rng = np.zeros(3), np.random.default_rng(5)
    expected_draw = np.random.default_rng(5).random()
    got = student("inplace")(a, rng)
    assert a[0] == 99.0, "the student's in-place change did not reach the test's array"
    assert got == expected_draw
    assert rng.random() == np.random.default_rng(5).random(2)[1], "generator not advanced"


def test_repeated_draws_in_one_round_trip_and_advances_the_generator(student) -> None:
    rng = np.random.default_rng(3)
    local = np.random.default_rng(3)
    assert repeated(50, student("draw"), rng) == [int(local.integers(10)) for _ in range(50)]
    assert rng.integers(10) == local.integers(10)


def test_course_dataclasses_cross_by_value(student) -> None:
    P = np.full((2, 1, 2), 0.5)
    mdp = TabularMDP(P, np.zeros((2, 1)), 0.9)
    assert student("shape_of")(mdp) == (2, 1, 0.9)


def test_the_students_objects_stay_behind_a_handle(student) -> None:
    buf = student("Buffer")()
    assert isinstance(buf, ev.StudentObject)
    buf.add(np.ones(2))
    buf.add(3)
    assert len(buf) == 2 and buf.items[1] == 3


def test_a_course_object_the_student_built_is_rebuilt_without_their_functions(student) -> None:
    from rlcourse.nn import Sequential

    net = student("net_of_mine")(0)
    assert type(net) is Sequential, "a network must come back as the course's class"
    x = np.ones((1, 3), dtype=np.float32)
    assert net(x).shape == (1, 2)
    assert isinstance(net.helper, Withheld)
    with pytest.raises(EvidenceError, match="does not run the student's"):
        net.helper(1)


def test_the_grader_objects_show_only_public_attributes(student) -> None:
    class Secretive:
        value = 21
        _secret = "the hidden tests"

    assert student("poke")(Secretive()) == 42
    with pytest.raises(AttributeError, match="private attribute"):
        student("sneak")(Secretive())
    with pytest.raises(AttributeError, match="private attribute"):
        student("globals_of")(_test_cell_function(lambda: None))


def _test_cell_function(fn):  # noqa: ANN001, ANN202
    """``fn`` as if a test cell defined it (functions of other libraries are not lent)."""
    fn.__module__ = "__main__"
    return fn


def test_callbacks_run_the_graders_function(student) -> None:
    assert student("call_back")(_test_cell_function(lambda x: x * 10), 4) == 41
    with pytest.raises(EvidenceError, match="lends no module"):
        student("call_back")(os.getcwd, 4)


def test_warnings_and_errors_of_the_students_code_cross(student) -> None:
    with pytest.warns(RuntimeWarning, match="careful"):
        assert student("warns")() == 1
    with pytest.raises(ZeroDivisionError):
        student("boom")()
    with pytest.raises(NameError, match="nothing_here"):
        student("nothing_here")()


def test_a_module_or_builtin_is_never_handed_out() -> None:
    codec = ev._TrustedCodec("trusted", {}, lambda h, i: None)
    for thing in (os, os.system, open, type, eval):
        header, _, _ = codec.encode(thing)
        assert header["n"] == "withheld" and header["$h"] == 0, thing


@pytest.mark.parametrize(
    "header",
    [
        {"$a": 0, "dtype": "|O", "shape": [1]},  # object arrays (pickle) are refused
        {"$a": 0, "dtype": "<f8", "shape": [3]},  # bytes do not match the shape
        {"$obj": "os:system", "state": {}},  # only the course's classes are rebuilt
        {"$obj": "rlcourse.grading.evidence:StudentKernel", "state": {}},
        {"$g": "Evil", "state": {}, "r": 0},
        {"$f": "1e999"},
        {"$h": 5, "s": "trusted"},  # a handle the grader never gave
        {"$unknown": 1},
    ],
)
def test_malformed_evidence_is_refused(header) -> None:
    codec = Codec("trusted", {}, lambda h, i: None)
    with pytest.raises(EvidenceError):
        codec.decode(header, [b"\0" * 8])


def test_frames_are_bounded_and_checked() -> None:
    header, buffers = unpack(pack({"x": 1}, [b"abc"]))
    assert header == {"x": 1} and buffers == [b"abc"]
    with pytest.raises(EvidenceError):
        unpack(pack({"x": 1}, [b"abc"])[:-1])
    with pytest.raises(EvidenceError):
        unpack(b"\x01" * 7)


class _SlowFirstReplyKernel:
    """A kernel client whose kernel answers requests in order, none before ``delay`` seconds
    (a kernel still starting on a loaded machine): each answer is a shell reply and, on IOPub,
    the ``idle`` of its request, both there from the moment it is answered."""

    def __init__(self, delay: float) -> None:
        import time

        self.clock, self.ready_at = time.monotonic, time.monotonic() + delay
        self.requests: list[str] = []
        self.shell_read = self.iopub_read = 0

    def kernel_info(self) -> str:
        self.requests.append(f"r{len(self.requests)}")
        return self.requests[-1]

    def _next(self, read: int, timeout: float) -> str:
        import queue
        import time

        if read >= len(self.requests) or self.clock() + timeout < self.ready_at:
            time.sleep(timeout)
            raise queue.Empty
        time.sleep(max(0.0, self.ready_at - self.clock()))
        return self.requests[read]

    def get_shell_msg(self, timeout: float) -> dict:
        rid = self._next(self.shell_read, timeout)
        self.shell_read += 1
        return {"parent_header": {"msg_id": rid}}

    def get_iopub_msg(self, timeout: float) -> dict:
        rid = self._next(self.iopub_read, timeout)
        self.iopub_read += 1
        idle = {"execution_state": "idle"}
        return {"parent_header": {"msg_id": rid}, "msg_type": "status", "content": idle}


def test_a_kernel_slow_to_give_its_first_reply_is_still_reached() -> None:
    # A first reply later than the 1 s a request waits once kept every later reply one request
    # behind: the first submission of a batch on a loaded machine waited out the cell's limit.
    kernel = ev.StudentKernel.__new__(ev.StudentKernel)
    kernel.client = _SlowFirstReplyKernel(delay=1.5)
    kernel._ready(timeout=6.0)
    client = kernel.client
    assert len(client.requests) <= 3
    assert client.iopub_read == len(client.requests), "IOPub is left with none of ours"
