"""A thin FMI 2.0 co-simulation client for the tests, built on fmpy's ctypes bindings.

``fmpy.fmi2.FMU2Slave`` loads the binary and binds all 34 functions (it fails on a missing one).
Its convenience methods raise on any status above fmi2Warning, so the tests call the bound C
functions directly (:meth:`Instance.call`) to see the exact status of every call, and instantiate
with their own callbacks so that they can pass NULL memory functions, odd resource locations, a
wrong GUID, and collect every log message per instance.

Log messages: the FMU calls the variadic logger with a format and arguments; fmpy's native logger
proxy formats them with vsnprintf and hands the result to one process-wide Python function
(:func:`_collect`). Each instance passes a distinct componentEnvironment, so messages are sorted by
instance.
"""

from __future__ import annotations

import ctypes
import itertools
import math
import pathlib
import struct
import threading
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p
from dataclasses import dataclass

import fmpy
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2StepFinishedTYPE,
)
from fmpy.logging import addLoggerProxy

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
STATUS_NAMES = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
FMI2_TRUE, FMI2_FALSE = 1, 0
CO_SIMULATION = 1
# fmi2StatusKind
DO_STEP_STATUS, PENDING_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED = range(4)

#: The 34 functions of the FMI 2.0 co-simulation interface (common + CS).
FMI2_CS_FUNCTIONS = sorted("""
fmi2GetTypesPlatform fmi2GetVersion fmi2SetDebugLogging fmi2Instantiate fmi2FreeInstance
fmi2SetupExperiment fmi2EnterInitializationMode fmi2ExitInitializationMode fmi2Terminate fmi2Reset
fmi2GetReal fmi2GetInteger fmi2GetBoolean fmi2GetString fmi2SetReal fmi2SetInteger fmi2SetBoolean
fmi2SetString fmi2GetFMUstate fmi2SetFMUstate fmi2FreeFMUstate fmi2SerializedFMUstateSize
fmi2SerializeFMUstate fmi2DeSerializeFMUstate fmi2GetDirectionalDerivative
fmi2SetRealInputDerivatives fmi2GetRealOutputDerivatives fmi2DoStep fmi2CancelStep fmi2GetStatus
fmi2GetRealStatus fmi2GetIntegerStatus fmi2GetBooleanStatus fmi2GetStringStatus
""".split())
assert len(FMI2_CS_FUNCTIONS) == 34


@dataclass
class LogRecord:
    env: int | None
    instance_name: str
    status: int
    category: str
    message: str

    def __str__(self) -> str:
        return f"[{STATUS_NAMES[self.status] if 0 <= self.status < 6 else self.status}]" \
               f"[{self.category}] {self.message}"


_LOG: list[LogRecord] = []
_LOG_LOCK = threading.Lock()


def _dec(b) -> str:
    if b is None:
        return ""
    if isinstance(b, bytes):
        return b.decode("utf-8", "replace")
    return str(b)


def _collect(env, instance_name, status, category, message):
    rec = LogRecord(env, _dec(instance_name), int(status), _dec(category), _dec(message))
    with _LOG_LOCK:
        _LOG.append(rec)


_LOGGER = fmi2CallbackLoggerTYPE(_collect)
_ENV_IDS = itertools.count(1000)


def make_callbacks(env_id: int, null_memory: bool = False,
                   null_logger: bool = False) -> fmi2CallbackFunctions:
    """Callbacks with the collecting logger (through fmpy's vsnprintf proxy), or a NULL one."""
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE() if null_logger else _LOGGER
    if null_memory:
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE()
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE()
    else:
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    cb.stepFinished = fmi2StepFinishedTYPE()
    cb.componentEnvironment = c_void_p(env_id)
    if not null_logger:
        addLoggerProxy(byref(cb))
    return cb


def logs_for(env_id: int) -> list[LogRecord]:
    with _LOG_LOCK:
        return [r for r in _LOG if r.env == env_id]


class Fmu:
    """An extracted FMU: its directory, model description and variables by name."""

    def __init__(self, unzipdir: str | pathlib.Path):
        self.dir = pathlib.Path(unzipdir)
        self.md = fmpy.read_model_description(str(self.dir))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.by_vr = {(v.type, v.valueReference): v for v in self.md.modelVariables}
        self.model_identifier = self.md.coSimulation.modelIdentifier
        self.library = self.dir / "binaries" / "linux64" / f"{self.model_identifier}.so"

    def var(self, name: str):
        return self.vars[name]

    def vr(self, name: str) -> int:
        return self.vars[name].valueReference

    def names(self, causality=None, type_=None, variability=None) -> list[str]:
        return [v.name for v in self.md.modelVariables
                if (causality is None or v.causality == causality)
                and (type_ is None or v.type == type_)
                and (variability is None or v.variability == variability)]

    def resource_uri(self) -> str:
        return (self.dir / "resources").as_uri()


def parse_start(v):
    """The XML start value as a Python value of the variable's type (None when absent)."""
    s = v.start
    if s is None:
        return None
    if v.type == "Real":
        return float(s)
    if v.type in ("Integer", "Enumeration"):
        return int(s)
    if v.type == "Boolean":
        if isinstance(s, bool):
            return s
        return str(s).strip().lower() in ("true", "1")
    return str(s)


_DEFAULT = object()


def _c_string(s: str | bytes | None) -> bytes | None:
    """A str as UTF-8; bytes as given (to pass strings that are not UTF-8); None as NULL."""
    return s if s is None or isinstance(s, bytes) else s.encode()


class Instance:
    """One FMU instance. Every ``call``/``set_*``/``get_*``/``do_step`` returns the raw status.

    ``callbacks``: ``"collect"`` (the collecting logger), ``"null-logger"`` (a callbacks struct
    whose logger is NULL) or ``"null"`` (a NULL callbacks struct).
    """

    def __init__(self, fmu: Fmu, name: str | None = "lipjaw",
                 guid: str | bytes | None = _DEFAULT,
                 resource_location: str | bytes | None = _DEFAULT, null_memory: bool = False,
                 logging_on: bool = False, library_dir: pathlib.Path | None = None,
                 callbacks: str = "collect"):
        assert callbacks in ("collect", "null-logger", "null"), callbacks
        self.fmu = fmu
        self.slave = FMU2Slave(guid=fmu.md.guid, unzipDirectory=str(library_dir or fmu.dir),
                               modelIdentifier=fmu.model_identifier,
                               instanceName=name if name is not None else "null")
        self.env_id = next(_ENV_IDS)
        self.callbacks = make_callbacks(self.env_id, null_memory,
                                        null_logger=callbacks != "collect")
        g = fmu.md.guid if guid is _DEFAULT else guid
        rl = fmu.resource_uri() if resource_location is _DEFAULT else resource_location
        f = self.slave._functions["fmi2Instantiate"]
        self.component = f(
            None if name is None else name.encode(),
            CO_SIMULATION,
            _c_string(g),
            _c_string(rl),
            None if callbacks == "null" else byref(self.callbacks),
            FMI2_FALSE,
            FMI2_TRUE if logging_on else FMI2_FALSE,
        )
        self.slave.component = self.component
        self.freed = False

    # -- raw access -------------------------------------------------------------------------
    def call(self, fname: str, *args) -> int:
        return self.slave._functions[fname](self.component, *args)

    def logs(self) -> list[LogRecord]:
        return logs_for(self.env_id)

    def log_text(self) -> str:
        return "\n".join(str(r) for r in self.logs())

    def clear_logs(self) -> None:
        with _LOG_LOCK:
            _LOG[:] = [r for r in _LOG if r.env != self.env_id]

    def free(self) -> None:
        if not self.freed and self.component:
            self.slave._functions["fmi2FreeInstance"](self.component)
        self.freed = True
        try:
            self.slave.freeLibrary()
        except Exception:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.free()

    # -- variables --------------------------------------------------------------------------
    def _vrs(self, names):
        return [n if isinstance(n, int) else self.fmu.vr(n) for n in names]

    def set_real(self, names, values) -> int:
        vrs = self._vrs(names)
        return self.call("fmi2SetReal", (c_uint * len(vrs))(*vrs), len(vrs),
                         (c_double * len(vrs))(*values))

    def set_integer(self, names, values) -> int:
        vrs = self._vrs(names)
        return self.call("fmi2SetInteger", (c_uint * len(vrs))(*vrs), len(vrs),
                         (c_int * len(vrs))(*values))

    def set_boolean(self, names, values) -> int:
        vrs = self._vrs(names)
        return self.call("fmi2SetBoolean", (c_uint * len(vrs))(*vrs), len(vrs),
                         (c_int * len(vrs))(*[FMI2_TRUE if v else FMI2_FALSE for v in values]))

    def set_string(self, names, values) -> int:
        vrs = self._vrs(names)
        return self.call("fmi2SetString", (c_uint * len(vrs))(*vrs), len(vrs),
                         (c_char_p * len(vrs))(*[v.encode() for v in values]))

    def get_real(self, names) -> tuple[int, list[float]]:
        vrs = self._vrs(names)
        out = (c_double * len(vrs))()
        st = self.call("fmi2GetReal", (c_uint * len(vrs))(*vrs), len(vrs), out)
        return st, list(out)

    def get_integer(self, names) -> tuple[int, list[int]]:
        vrs = self._vrs(names)
        out = (c_int * len(vrs))()
        st = self.call("fmi2GetInteger", (c_uint * len(vrs))(*vrs), len(vrs), out)
        return st, list(out)

    def get_boolean(self, names) -> tuple[int, list[bool]]:
        vrs = self._vrs(names)
        out = (c_int * len(vrs))()
        st = self.call("fmi2GetBoolean", (c_uint * len(vrs))(*vrs), len(vrs), out)
        return st, [bool(x) for x in out]

    def get_string(self, names) -> tuple[int, list[str]]:
        vrs = self._vrs(names)
        out = (c_char_p * len(vrs))()
        st = self.call("fmi2GetString", (c_uint * len(vrs))(*vrs), len(vrs), out)
        return st, [_dec(x) for x in out]

    def set_value(self, name: str, value) -> int:
        t = self.fmu.var(name).type
        if t == "Real":
            return self.set_real([name], [value])
        if t in ("Integer", "Enumeration"):
            return self.set_integer([name], [value])
        if t == "Boolean":
            return self.set_boolean([name], [value])
        return self.set_string([name], [value])

    def get_value(self, name: str) -> tuple[int, object]:
        t = self.fmu.var(name).type
        if t == "Real":
            st, v = self.get_real([name])
        elif t in ("Integer", "Enumeration"):
            st, v = self.get_integer([name])
        elif t == "Boolean":
            st, v = self.get_boolean([name])
        else:
            st, v = self.get_string([name])
        return st, v[0]

    def outputs(self) -> dict[str, object]:
        """Every output's current value (asserting the Get calls succeed)."""
        out = {}
        for n in self.fmu.names(causality="output"):
            st, v = self.get_value(n)
            assert st == OK, f"get {n}: {STATUS_NAMES[st]}\n{self.log_text()}"
            out[n] = v
        return out

    # -- lifecycle --------------------------------------------------------------------------
    def setup(self, start: float = 0.0, stop: float | None = None, tolerance: float | None = None) -> int:
        return self.call("fmi2SetupExperiment",
                         FMI2_FALSE if tolerance is None else FMI2_TRUE, tolerance or 0.0,
                         start, FMI2_FALSE if stop is None else FMI2_TRUE, stop or 0.0)

    def initialize(self, params: dict | None = None, start: float = 0.0, stop: float | None = None,
                   tolerance: float | None = None) -> None:
        """setupExperiment, set parameters, enter and exit initialisation; asserts OK."""
        assert self.component, "instantiation returned NULL"
        st = self.setup(start, stop, tolerance)
        assert st == OK, f"setupExperiment: {STATUS_NAMES[st]}\n{self.log_text()}"
        for k, v in (params or {}).items():
            st = self.set_value(k, v)
            assert st == OK, f"set {k}={v}: {STATUS_NAMES[st]}\n{self.log_text()}"
        st = self.call("fmi2EnterInitializationMode")
        assert st == OK, f"enterInitializationMode: {STATUS_NAMES[st]}\n{self.log_text()}"
        st = self.call("fmi2ExitInitializationMode")
        assert st == OK, f"exitInitializationMode: {STATUS_NAMES[st]}\n{self.log_text()}"

    def do_step(self, t: float, h: float, no_set_prior: bool = False) -> int:
        # Default fmi2False: the tests roll back with fmi2SetFMUstate after stepping, which
        # fmi2True (noSetFMUStatePriorToCurrentPoint) promises not to do. fmpy.simulate_fmu
        # (the paper runs) sends fmi2True.
        return self.call("fmi2DoStep", t, h, FMI2_TRUE if no_set_prior else FMI2_FALSE)

    def real_status(self, kind: int) -> tuple[int, float]:
        v = c_double()
        st = self.call("fmi2GetRealStatus", kind, byref(v))
        return st, v.value

    def boolean_status(self, kind: int) -> tuple[int, bool]:
        v = c_int()
        st = self.call("fmi2GetBooleanStatus", kind, byref(v))
        return st, bool(v.value)

    # -- FMU state --------------------------------------------------------------------------
    def get_state(self) -> tuple[int, c_void_p]:
        s = c_void_p()
        st = self.call("fmi2GetFMUstate", byref(s))
        return st, s

    def set_state(self, s: c_void_p) -> int:
        return self.call("fmi2SetFMUstate", s)

    def free_state(self, s: c_void_p) -> int:
        return self.call("fmi2FreeFMUstate", byref(s))

    def serialize(self, s: c_void_p) -> tuple[int, bytes]:
        size = c_size_t()
        st = self.call("fmi2SerializedFMUstateSize", s, byref(size))
        if st != OK:
            return st, b""
        buf = ctypes.create_string_buffer(size.value)
        st = self.call("fmi2SerializeFMUstate", s, buf, size.value)
        return st, buf.raw

    def deserialize(self, data: bytes) -> tuple[int, c_void_p]:
        s = c_void_p()
        buf = ctypes.create_string_buffer(data, len(data))
        st = self.call("fmi2DeSerializeFMUstate", buf, len(data), byref(s))
        return st, s


def bits(x: float) -> int:
    """The IEEE-754 bit pattern of a double (for bit-for-bit comparisons)."""
    return struct.unpack("<q", struct.pack("<d", x))[0]


def same_bits(a: dict | list, b: dict | list) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same_bits([a[k]], [b[k]]) for k in a)
    return len(a) == len(b) and all(
        (bits(x) == bits(y)) if isinstance(x, float) and isinstance(y, float) else x == y
        for x, y in zip(a, b))


def all_finite(values: dict) -> bool:
    return all(math.isfinite(v) for v in values.values() if isinstance(v, float))


#: Communication step of the FMI-semantics tests (state, lifecycle, bad input): the paper
#: protocol's 5 ms, which they were written for; the FMU's default is lx.COMM_STEP (10 ms).
SEMANTICS_STEP = 0.005


def drive(inst: Instance, inputs: dict[str, list[tuple[float, float]]], t0: float, n: int,
          h: float = SEMANTICS_STEP) -> list[dict]:
    """Runs ``n`` communication steps from ``t0`` like the runner: set inputs at t, step h.

    Asserts every step returns OK; returns the outputs after each step.
    """
    import lipjaw_experiments as lx

    hist = []
    for k in range(n):
        t = t0 + k * h
        if inputs:
            names = sorted(inputs)
            st = inst.set_real(names, [lx.profile_at(inputs[m], t) for m in names])
            assert st == OK, f"set inputs at t={t}: {STATUS_NAMES[st]}\n{inst.log_text()}"
        st = inst.do_step(t, h)
        assert st == OK, f"doStep t={t} h={h}: {STATUS_NAMES[st]}\n{inst.log_text()}"
        hist.append(inst.outputs())
    return hist


POINTER = POINTER  # re-export for tests


def run_isolated(fn, timeout: float = 120.0) -> int:
    """Runs ``fn()`` in a forked child so that a crash of the FMU cannot take pytest down.

    Returns 0 if ``fn`` returned, 1 on an assertion failure (printed), 2 on another exception,
    and ``-signal`` if the child was killed by a signal (e.g. -11 for a segmentation fault).
    """
    import os
    import signal
    import sys
    import time
    import traceback

    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        code = 0
        try:
            fn()
        except AssertionError:
            traceback.print_exc()
            code = 1
        except BaseException:
            traceback.print_exc()
            code = 2
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    deadline = time.monotonic() + timeout
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            return -signal.SIGKILL
        time.sleep(0.01)
    if os.WIFSIGNALED(status):
        return -os.WTERMSIG(status)
    return os.WEXITSTATUS(status)
