"""Values as data between two kernels: JSON plus raw array bytes, never pickle.

What crosses from a student's kernel to the grader is *evidence*: numbers, arrays, the state
of a random generator, the attributes of an object of one of the course's own classes. It is
parsed here by code that validates every field, so no value that arrives can run code in the
process that reads it. Anything that is not data (a function, an object of a class the
student wrote, a trusted object the other side may only use) crosses as a *handle*: a number
that names it in the registry of the side that owns it, which the other side can only call
back through.

A frame is ``[header length][n buffers][buffer lengths...][header JSON][buffers...]``, all
lengths as little-endian 64-bit integers and the whole frame bounded by :data:`MAX_FRAME`.
In the header, JSON's own types stand for themselves and tagged objects (keys starting with
``$``) for the rest:

``{"$f": "nan"}`` a non-finite float; ``{"$t": [...]}`` a tuple; ``{"$d": [[k, v], ...]}`` a
dict; ``{"$set": [...]}``; ``{"$sl": [start, stop, step]}`` a slice; ``{"$a": i, "dtype",
"shape", "r"}`` an array in buffer ``i``; ``{"$s": i, "dtype"}`` a numpy scalar;
``{"$g": bit generator name, "state", "r"}`` a ``numpy.random.Generator``; ``{"$u": name}`` a
numpy ufunc; ``{"$obj": "module:Class", "state": {...}}`` an object of the ``rlcourse``
package rebuilt from its attributes; ``{"$h": id, "s": side}`` a handle.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
import struct
from collections.abc import Callable
from typing import Any

import numpy as np

#: Largest frame either side accepts, header and arrays together.
MAX_FRAME = 256 << 20
#: Deepest nesting of containers accepted.
MAX_DEPTH = 64
ARRAY_KINDS = "biufc"
BIT_GENERATORS = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")
_LEN = struct.Struct("<Q")


class EvidenceError(Exception):
    """Data from the other kernel that is malformed, too large, or not allowed."""


class Withheld:
    """Stands where an object rebuilt from evidence held a function of the student's: the
    grader never calls student code through an object it rebuilt (an agent is judged by its
    parameters, not by code that came with them)."""

    def __init__(self, what: str) -> None:
        self.what = what

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        raise EvidenceError(f"the grader does not run the student's {self.what} inside an object")

    def __repr__(self) -> str:
        return f"<withheld {self.what}>"


def _rlcourse_class(obj: Any) -> bool:
    module = type(obj).__module__ or ""
    return module.startswith("rlcourse.") and not module.startswith("rlcourse.grading")


class Codec:
    """Encodes values for the other side and decodes what it sends.

    Parameters
    ----------
    side : "trusted" or "student"
        Which side this codec serves; it decides which objects cross by value.
    handles : dict
        This side's registry: handle id -> object, shared by every message of a session.
    proxy : callable
        ``proxy(handle_id, info)`` makes the local stand-in for the other side's handle.
    by_value : tuple of types
        Classes (beyond data and ``rlcourse`` dataclasses) this side sends by value.
    """

    def __init__(
        self,
        side: str,
        handles: dict[int, Any],
        proxy: Callable[[int, dict], Any],
        by_value: tuple[type, ...] = (),
    ) -> None:
        self.side = side
        self.other = "student" if side == "trusted" else "trusted"
        self.handles = handles
        self.proxy = proxy
        self.by_value = by_value
        self._ids: dict[int, int] = {}

    # -- encoding ------------------------------------------------------------------------
    def handle(self, obj: Any) -> dict:
        key = id(obj)
        hid = self._ids.get(key)
        if hid is None or self.handles.get(hid) is not obj:
            hid = len(self.handles) + 1
            self.handles[hid] = obj
            self._ids[key] = hid
        return {"$h": hid, "s": self.side, "c": callable(obj), "n": type(obj).__name__}

    def encode(self, value: Any) -> tuple[Any, list[bytes], list[Any]]:
        """Return ``(header, buffers, refs)``: ``refs`` are the arrays and generators sent,
        in the order of their ``"r"`` numbers (what a write-back refers to)."""
        buffers: list[bytes] = []
        refs: list[Any] = []
        return self._enc(value, buffers, refs, 0), buffers, refs

    def _enc(self, v: Any, buffers: list[bytes], refs: list[Any], depth: int) -> Any:
        kind = type(v)
        if kind is str or kind is int or kind is bool or v is None:
            return v
        if kind is float:
            return v if math.isfinite(v) else {"$f": repr(v)}
        if depth > MAX_DEPTH:
            raise EvidenceError("value nested too deeply to send")
        if kind is np.ndarray:
            return self._enc_array(v, buffers, refs, depth)
        if kind is list:
            return [self._enc(x, buffers, refs, depth + 1) for x in v]
        if kind is dict:
            if all(type(k) is str and not k.startswith("$") for k in v):
                return {k: self._enc(x, buffers, refs, depth + 1) for k, x in v.items()}
            return {
                "$d": [
                    [
                        self._enc(k, buffers, refs, depth + 1),
                        self._enc(x, buffers, refs, depth + 1),
                    ]
                    for k, x in v.items()
                ]
            }
        if kind is tuple:
            return {"$t": [self._enc(x, buffers, refs, depth + 1) for x in v]}
        return self._enc_other(v, buffers, refs, depth)

    def _enc_array(self, v: np.ndarray, buffers: list[bytes], refs: list[Any], depth: int) -> Any:
        if v.dtype.kind not in ARRAY_KINDS:
            return self._enc(v.tolist(), buffers, refs, depth + 1)
        buffers.append(v.tobytes())
        refs.append(v)
        return {
            "$a": len(buffers) - 1,
            "dtype": v.dtype.str,
            "shape": list(v.shape),
            "r": len(refs) - 1,
        }

    def _enc_other(self, v: Any, buffers: list[bytes], refs: list[Any], depth: int) -> Any:
        own = getattr(v, "_rlcourse_handle", None)
        if isinstance(own, tuple) and len(own) == 2:  # a proxy: refer back to the original
            return {"$h": own[1], "s": own[0]}
        if isinstance(v, bool | str) or v is None:
            return bool(v) if isinstance(v, bool) else (None if v is None else str(v))
        if isinstance(v, int) and not isinstance(v, np.integer):
            return int(v)
        if isinstance(v, float) and not isinstance(v, np.floating):
            return self._enc(float(v), buffers, refs, depth)
        if isinstance(v, np.ndarray):
            return self._enc_array(np.asarray(v), buffers, refs, depth)
        if isinstance(v, np.generic) and np.dtype(type(v)).kind in ARRAY_KINDS:
            buffers.append(np.asarray(v).tobytes())
            return {"$s": len(buffers) - 1, "dtype": np.asarray(v).dtype.str}
        if isinstance(v, list | tuple | dict) and not hasattr(v, "_fields"):
            plain = list if isinstance(v, list) else tuple if isinstance(v, tuple) else dict
            return self._enc(plain(v), buffers, refs, depth)
        if isinstance(v, set | frozenset):
            return {"$set": [self._enc(x, buffers, refs, depth + 1) for x in v]}
        if isinstance(v, slice):
            return {
                "$sl": [self._enc(x, buffers, refs, depth + 1) for x in (v.start, v.stop, v.step)]
            }
        if isinstance(v, np.random.Generator):
            name = type(v.bit_generator).__name__
            if name in BIT_GENERATORS:
                refs.append(v)
                state = self._enc(v.bit_generator.state, buffers, refs, depth + 1)
                return {"$g": name, "state": state, "r": len(refs) - 1}
        if isinstance(v, np.ufunc):
            return {"$u": v.__name__}
        if self._by_value(v):
            cls = type(v)
            state = {k: self._enc(x, buffers, refs, depth + 1) for k, x in vars(v).items()}
            return {"$obj": f"{cls.__module__}:{cls.__qualname__}", "state": state}
        return self.handle(v)

    def _by_value(self, v: Any) -> bool:
        if isinstance(v, type) or not hasattr(v, "__dict__") or not _rlcourse_class(v):
            return False
        if dataclasses.is_dataclass(v) or isinstance(v, self.by_value):
            return True
        # The student's objects of the course's classes (a network, an agent) come back as
        # their attributes, so the grader rebuilds them with its own code.
        return self.side == "student"

    # -- decoding ------------------------------------------------------------------------
    def decode(self, header: Any, buffers: list[bytes]) -> tuple[Any, list[Any]]:
        """Return ``(value, refs)``; raise :class:`EvidenceError` on anything malformed."""
        refs: dict[int, Any] = {}
        value = self._dec(header, buffers, refs, 0, inside_obj=False)
        return value, [refs[k] for k in sorted(refs)]

    def _dec(self, h: Any, buffers: list[bytes], refs: dict, depth: int, inside_obj: bool) -> Any:
        kind = type(h)
        if kind is str or kind is int or kind is float or kind is bool or h is None:
            return h
        if depth > MAX_DEPTH:
            raise EvidenceError("value nested too deeply")
        if kind is list:
            return [self._dec(x, buffers, refs, depth + 1, inside_obj) for x in h]
        if kind is not dict:
            raise EvidenceError("malformed value")
        tag = next(iter(h), "")
        if not tag.startswith("$"):  # a dict of str keys
            return {k: self._dec(x, buffers, refs, depth + 1, inside_obj) for k, x in h.items()}

        def sub(x: Any) -> Any:
            return self._dec(x, buffers, refs, depth + 1, inside_obj)

        if tag == "$f":
            text = h["$f"]
            if text not in ("nan", "inf", "-inf"):
                raise EvidenceError("malformed float")
            return float(text)
        if tag == "$t":
            return tuple(sub(x) for x in _list(h["$t"]))
        if tag == "$d":
            out = {}
            for pair in _list(h["$d"]):
                if not isinstance(pair, list) or len(pair) != 2:
                    raise EvidenceError("malformed dict")
                key = sub(pair[0])
                try:
                    out[key] = sub(pair[1])
                except TypeError:
                    raise EvidenceError("unhashable dict key") from None
            return out
        if tag == "$set":
            try:
                return {sub(x) for x in _list(h["$set"])}
            except TypeError:
                raise EvidenceError("unhashable set member") from None
        if tag == "$sl":
            parts = [sub(x) for x in _list(h["$sl"])]
            if len(parts) != 3 or not all(p is None or isinstance(p, int) for p in parts):
                raise EvidenceError("malformed slice")
            return slice(*parts)
        if tag == "$a":
            arr = _array(buffers, h["$a"], h.get("dtype"), h.get("shape"))
            refs[_ref(h)] = arr
            return arr
        if tag == "$s":
            return _array(buffers, h["$s"], h.get("dtype"), [])[()]
        if tag == "$g":
            name = h["$g"]
            if name not in BIT_GENERATORS:
                raise EvidenceError(f"unknown bit generator {name!r}")
            bit = getattr(np.random, name)()
            try:
                bit.state = sub(h.get("state"))
            except (TypeError, ValueError, KeyError) as err:
                raise EvidenceError(f"bad generator state: {err}") from None
            gen = np.random.Generator(bit)
            refs[_ref(h)] = gen
            return gen
        if tag == "$u":
            fn = getattr(np, str(h["$u"]), None)
            if not isinstance(fn, np.ufunc):
                raise EvidenceError("unknown ufunc")
            return fn
        if tag == "$obj":
            return self._rebuild(h, buffers, refs, depth)
        if tag == "$h":
            hid, side = h["$h"], h.get("s")
            if not isinstance(hid, int):
                raise EvidenceError("malformed handle")
            if side == self.side:
                if hid == 0:
                    raise EvidenceError(
                        "the grader lends no module, class, builtin or library function"
                    )
                if hid not in self.handles:
                    raise EvidenceError("unknown handle")
                return self.handles[hid]
            if side != self.other:
                raise EvidenceError("malformed handle")
            if inside_obj and self.side == "trusted":
                return Withheld(f"{h.get('n', 'object')}")
            return self.proxy(hid, h)
        raise EvidenceError(f"unknown tag {tag!r}")

    def _rebuild(self, h: dict, buffers: list[bytes], refs: dict, depth: int) -> Any:
        where = h["$obj"]
        if not isinstance(where, str) or where.count(":") != 1:
            raise EvidenceError("malformed object")
        module_name, qualname = where.split(":")
        if not module_name.startswith("rlcourse.") or module_name.startswith("rlcourse.grading"):
            raise EvidenceError(f"objects of {module_name!r} do not cross")
        if not all(part.isidentifier() for part in qualname.split(".")):
            raise EvidenceError("malformed class name")
        try:
            cls: Any = importlib.import_module(module_name)
            for part in qualname.split("."):
                cls = getattr(cls, part)
        except (ImportError, AttributeError):
            raise EvidenceError(f"no class {where}") from None
        if not isinstance(cls, type) or cls.__module__ != module_name:
            raise EvidenceError(f"{where} is not a class of the course")
        state = h.get("state")
        if not isinstance(state, dict):
            raise EvidenceError("malformed object state")
        obj = cls.__new__(cls)
        for key, x in state.items():
            if not isinstance(key, str) or not key.isidentifier():
                raise EvidenceError("malformed attribute name")
            object.__setattr__(obj, key, self._dec(x, buffers, refs, depth + 1, inside_obj=True))
        return obj


def _list(x: Any) -> list:
    if not isinstance(x, list):
        raise EvidenceError("malformed value")
    return x


def _ref(h: dict) -> int:
    r = h.get("r")
    if not isinstance(r, int) or r < 0:
        raise EvidenceError("malformed reference")
    return r


def _array(buffers: list[bytes], index: Any, dtype: Any, shape: Any) -> np.ndarray:
    if not isinstance(index, int) or not 0 <= index < len(buffers):
        raise EvidenceError("malformed array")
    if not isinstance(dtype, str) or not isinstance(shape, list):
        raise EvidenceError("malformed array")
    try:
        dt = np.dtype(dtype)
    except TypeError:
        raise EvidenceError(f"bad dtype {dtype!r}") from None
    if dt.kind not in ARRAY_KINDS or dt.hasobject or dt.fields is not None:
        raise EvidenceError(f"arrays of dtype {dtype!r} do not cross")
    if not all(isinstance(n, int) and n >= 0 for n in shape) or len(shape) > 32:
        raise EvidenceError("bad array shape")
    raw = buffers[index]
    if math.prod(shape) * dt.itemsize != len(raw):
        raise EvidenceError("array bytes do not match its shape")
    return np.frombuffer(raw, dtype=dt).reshape(shape).copy()


def _reject_constant(name: str) -> Any:
    raise EvidenceError(f"{name} is not JSON")


def pack(header: Any, buffers: list[bytes]) -> bytes:
    """One frame of ``header`` (JSON-able) and ``buffers``."""
    text = json.dumps(header, allow_nan=False, separators=(",", ":")).encode()
    parts = [_LEN.pack(len(text)), _LEN.pack(len(buffers))]
    parts += [_LEN.pack(len(b)) for b in buffers]
    size = sum(len(p) for p in parts) + len(text) + sum(len(b) for b in buffers)
    if size > MAX_FRAME:
        raise EvidenceError(f"a value of {size >> 20} MiB is too large to send")
    return b"".join([*parts, text, *buffers])


def unpack(frame: bytes) -> tuple[Any, list[bytes]]:
    """The header and buffers of ``frame``; raise :class:`EvidenceError` if malformed."""
    try:
        n_text, n_buf = _LEN.unpack_from(frame, 0)[0], _LEN.unpack_from(frame, 8)[0]
        if n_buf > 1_000_000:
            raise EvidenceError("too many arrays")
        lengths = [_LEN.unpack_from(frame, 16 + 8 * i)[0] for i in range(n_buf)]
    except struct.error:
        raise EvidenceError("truncated frame") from None
    start = 16 + 8 * n_buf
    if start + n_text + sum(lengths) != len(frame):
        raise EvidenceError("frame length mismatch")
    try:
        header = json.loads(frame[start : start + n_text], parse_constant=_reject_constant)
    except (ValueError, RecursionError):
        raise EvidenceError("header is not JSON") from None
    buffers, pos = [], start + n_text
    for n in lengths:
        buffers.append(frame[pos : pos + n])
        pos += n
    return header, buffers
