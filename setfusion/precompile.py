"""Compile the toolkit's kernels ahead of need: in a background process on a first run, or now.

A first run (empty numba cache) spends most of its extra time compiling kernels, one after the
other, in the order it reaches them, while the machine's other cores idle. The kernels a
``paper`` run compiles, with their exact argument types, are recorded in a manifest shipped
with the package (``kernels.json``, written by ``python benchmarks/bench_cold_start.py
--record``; ``tests/test_precompile.py`` fails when a kernel was added, renamed or given other
parameters since). On a first run :func:`background` starts a child process that compiles them
into numba's file cache in the order of the manifest's ``background`` schedule (the kernels the
run needs later first, tuned on a model of the recorded run: :func:`background_order`); when
the run reaches a kernel the child has finished, numba loads it from the cache instead of
compiling it. A kernel the run reaches first it compiles itself, as without the child, and
tells the child, which then passes over it. numba writes its cache files atomically, so the two
processes never see a half-written entry, and the child is only an accelerator: its failure,
or a stale manifest, costs time, never a result (the compiled code is the same either way).

* :func:`background` — the context manager the command line wraps a run in: starts the child
  only when the numba cache holds no kernel at all (:func:`setfusion.caches.kernels_cached`)
  and ``$SETFUSION_PRECOMPILE`` is not ``0``; kills and reaps it when the block exits; the
  child's output goes nowhere and it exits by itself when its parent dies;
* :func:`compile_kernels` — compile (or load) every manifest kernel now, in this process
  (``python -m experiments compile``);
* :class:`CompileRecorder` and :func:`write_manifest` — record a run's compilations and write
  the manifest, with the schedule of :func:`background_order`.
"""

from __future__ import annotations

import contextlib
import importlib
import inspect
import json
import os
import pkgutil
import re
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .caches import kernels_cached
from .errors import ConfigError

__all__ = [
    "ENV_VAR",
    "MANIFEST",
    "CompileRecorder",
    "Kernel",
    "Manifest",
    "background",
    "background_order",
    "cached_kernels",
    "compile_kernels",
    "decode_type",
    "enabled",
    "encode_type",
    "kernel_arity",
    "load_manifest",
    "simulate_cold_compile",
    "start_background",
    "stop_background",
    "toolkit_kernels",
    "write_manifest",
]

ENV_VAR = "SETFUSION_PRECOMPILE"
"""Environment variable: ``0`` (or ``off``, ``false``, ``no``) disables the background compile."""
MANIFEST = Path(__file__).with_name("kernels.json")
"""The shipped manifest: the kernels a ``paper`` run compiles, in the order it needs them."""
_OFF = ("0", "off", "false", "no")


# ----------------------------------------------------------------------------- argument types
_ARRAY = re.compile(r"(readonly )?array\((\w+), (\d+)d, ([CFA])\)")
"""numba's name of an aligned array type, ``[readonly ]array(dtype, Nd, layout)``."""


def encode_type(t: Any) -> Any:
    """A numba argument type as JSON: numba's name of a scalar or an array, a dict for a tuple.

    Raises
    ------
    ConfigError
        A type the manifest cannot express (extend this function and :func:`decode_type`).
    """
    from numba.core import types

    fields: Any = getattr(t, "types", ())  # a tuple type's members
    if isinstance(t, types.Array) and _ARRAY.fullmatch(str(t)):
        return str(t)
    if isinstance(t, types.BaseNamedTuple):
        cls: Any = getattr(t, "instance_class", None)
        return {"namedtuple": f"{cls.__module__}.{cls.__qualname__}",
                "fields": [encode_type(x) for x in fields]}
    if isinstance(t, types.BaseTuple):
        return {"tuple": [encode_type(x) for x in fields]}
    if isinstance(t, types.Boolean | types.Integer | types.Float):
        return str(t)
    raise ConfigError(f"kernel manifest: cannot record the argument type {t!r}")


def decode_type(spec: Any) -> Any:
    """The numba type that :func:`encode_type` wrote as ``spec``.

    Raises
    ------
    ConfigError
        ``spec`` names no type.
    """
    from numba.core import types

    if isinstance(spec, str) and (m := _ARRAY.fullmatch(spec)):
        layout: Any = m[4]
        return types.Array(decode_type(m[2]), int(m[3]), layout, readonly=bool(m[1]))
    if isinstance(spec, str):
        t = types.boolean if spec == "bool" else getattr(types, spec, None)
        if not isinstance(t, types.Boolean | types.Integer | types.Float):
            raise ConfigError(f"kernel manifest: unknown scalar type {spec!r}")
        return t
    if isinstance(spec, dict) and "namedtuple" in spec:
        module, _, name = str(spec["namedtuple"]).rpartition(".")
        cls = getattr(importlib.import_module(module), name)
        return types.BaseTuple.from_types([decode_type(x) for x in spec["fields"]], cls)
    if isinstance(spec, dict) and "tuple" in spec:
        return types.BaseTuple.from_types([decode_type(x) for x in spec["tuple"]])
    raise ConfigError(f"kernel manifest: cannot read the argument type {spec!r}")


# ----------------------------------------------------------------------------- the manifest
@dataclass(frozen=True)
class Kernel:
    """One compilation a recorded run made: a kernel and the argument types it was compiled for.

    Attributes
    ----------
    name : str
        ``module.function`` of the ``@njit(cache=True)`` function.
    args : tuple
        Its argument types, as :func:`encode_type` writes them.
    start : float
        When the run started compiling it (s after its first compilation started).
    seconds : float
        Compile time of the kernel itself (its callees' compilations excluded).
    calls : tuple of int
        Manifest indices of the kernels its compilation compiled on the way (its callees).
    """

    name: str
    args: tuple[Any, ...]
    start: float
    seconds: float
    calls: tuple[int, ...] = ()

    def dispatcher(self) -> Any:
        """The kernel's numba dispatcher (importing its module).

        Raises
        ------
        ConfigError
            The module or the function no longer exists.
        """
        module, _, qualname = self.name.rpartition(".")
        try:
            obj: Any = importlib.import_module(module)
        except ImportError as exc:
            raise ConfigError(f"kernel manifest: cannot import {module} ({exc})") from None
        for part in qualname.split("."):
            obj = getattr(obj, part, None)
        if obj is None or not hasattr(obj, "py_func"):
            raise ConfigError(f"kernel manifest: {self.name} is not a compiled kernel")
        return obj

    def signature(self) -> tuple[Any, ...]:
        """The argument types as numba types (the key numba caches the compilation under)."""
        return tuple(decode_type(a) for a in self.args)


@dataclass(frozen=True)
class Manifest:
    """The kernels a recorded run compiled, in the order it started compiling them.

    Attributes
    ----------
    kernels : tuple of Kernel
        In the run's order of need.
    background : tuple of int
        Indices into ``kernels``: the order the background process compiles them in
        (:func:`background_order`).
    others : tuple of str
        The toolkit's other cached kernels (``module.function``), which the run did not
        compile: a kernel in neither list is new, and the manifest is stale.
    recorded : dict
        How it was recorded (command, numba version, total compile time).
    """

    kernels: tuple[Kernel, ...]
    background: tuple[int, ...]
    others: tuple[str, ...] = ()
    recorded: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> str:
        """The manifest as the JSON text :func:`load_manifest` reads."""
        rows = [json.dumps({"kernel": k.name, "start": round(k.start, 3),
                            "seconds": round(k.seconds, 3), "calls": list(k.calls),
                            "args": list(k.args)}) for k in self.kernels]
        return (
            '{"recorded": ' + json.dumps(self.recorded) + ",\n"
            ' "kernels": [\n  ' + ",\n  ".join(rows) + "\n ],\n"
            ' "background": ' + json.dumps(list(self.background)) + ",\n"
            ' "others": [\n  ' + ",\n  ".join(json.dumps(n) for n in self.others) + "\n ]\n}\n"
        )


def load_manifest(path: str | Path | None = None) -> Manifest:
    """Read a manifest written by :func:`write_manifest` (default :data:`MANIFEST`).

    Raises
    ------
    ConfigError
        The file is missing or malformed.
    """
    path = MANIFEST if path is None else path
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
        kernels = tuple(Kernel(str(k["kernel"]), tuple(k["args"]), float(k["start"]),
                               float(k["seconds"]), tuple(int(i) for i in k["calls"]))
                        for k in doc["kernels"])
        return Manifest(kernels, tuple(int(i) for i in doc["background"]),
                        tuple(str(n) for n in doc.get("others", ())), dict(doc["recorded"]))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"kernel manifest {path}: {exc}") from None


# ----------------------------------------------------------------------------- compiling
def compile_kernels(kernels: Sequence[Kernel], *,
                    progress: Callable[[Kernel, float], None] | None = None,
                    skip: Callable[[Kernel], bool] | None = None) -> list[str]:
    """Compile each kernel for its recorded argument types (or load it from numba's cache).

    ``progress(kernel, seconds)`` is called after each; a kernel for which ``skip(kernel)`` is
    true is passed over. A kernel that fails (a stale manifest: a renamed kernel, changed
    argument types) is skipped; returns the failures, one line each.
    """
    failures: list[str] = []
    for k in kernels:
        if skip is not None and skip(k):
            continue
        t0 = time.perf_counter()
        try:
            k.dispatcher().compile(k.signature())
        except Exception as exc:  # noqa: BLE001 - a stale entry must not stop the others
            first = str(exc).splitlines()[0] if str(exc) else ""
            failures.append(f"{k.name}: {type(exc).__name__}: {first}")
        if progress is not None:
            progress(k, time.perf_counter() - t0)
    return failures


def cached_kernels(kernels: Sequence[Kernel]) -> int:
    """How many of ``kernels`` this process has compiled or loaded for their recorded types."""
    n = 0
    for k in kernels:
        try:
            n += k.signature() in k.dispatcher().overloads
        except ConfigError:  # named by the manifest, absent from this tree: not cached
            continue
    return n


# ----------------------------------------------------------------------------- background
def enabled() -> bool:
    """Whether the background compile may start (``$SETFUSION_PRECOMPILE`` is not ``0``)."""
    return os.environ.get(ENV_VAR, "1").strip().lower() not in _OFF


_CHILD = (
    "import sys; sys.path.insert(0, sys.argv[1]); "
    "from setfusion.precompile import _background_main; "
    "_background_main(sys.argv[2], int(sys.argv[3]))"
)


def start_background(manifest: str | Path | None = None) -> subprocess.Popen[bytes] | None:
    """Start the background compile of ``manifest``'s kernels; None if it cannot start.

    The child compiles in the manifest's ``background`` order, into the cache this process
    uses (it inherits the environment, ``$NUMBA_CACHE_DIR`` included, and imports this copy
    of the package). Its output goes nowhere; it holds the read end of a pipe whose other end
    only this process has, stops before its next kernel when that pipe closes, and at once
    when this process dies (however: a thread of the child watches its parent). Through the
    pipe :func:`background` tells it each kernel this process starts compiling, which it then
    leaves to this process.
    """
    root = str(Path(__file__).resolve().parent.parent)
    env = {**os.environ, ENV_VAR: "0"}  # the child never starts one of its own
    path = MANIFEST if manifest is None else manifest
    try:
        proc = subprocess.Popen([sys.executable, "-c", _CHILD, root, str(path), str(os.getpid())],
                                stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, env=env, start_new_session=True)
    except OSError:
        return None
    if proc.stdin is not None:  # a child that stops reading must never block this process
        os.set_blocking(proc.stdin.fileno(), False)
    return proc


def stop_background(proc: subprocess.Popen[bytes] | None) -> None:
    """Kill the background compile if it still runs, and reap it."""
    if proc is None:
        return
    with contextlib.suppress(OSError):
        if proc.poll() is None:
            proc.kill()
        if proc.stdin is not None:
            proc.stdin.close()
    proc.wait()


@contextlib.contextmanager
def background(manifest: str | Path | None = None, *,
               force: bool = False) -> Iterator[subprocess.Popen[bytes] | None]:
    """Compile the manifest's kernels in a child process while the block runs (first run only).

    The child (:func:`start_background`; ``manifest`` defaults to :data:`MANIFEST`) starts
    only if :func:`enabled` and numba's cache holds no kernel yet (``force``: whatever the
    cache holds); it is killed and reaped when the block exits, normally or not. Yields the
    child process, or None when none was started.
    """
    proc = None
    with contextlib.suppress(OSError):  # an unreadable cache: no accelerator, the run goes on
        if enabled() and (force or not kernels_cached()):
            proc = start_background(manifest)
    tell = _TellChild(proc) if proc is not None else None
    try:
        yield proc
    finally:
        if tell is not None:
            tell.close()
        stop_background(proc)


class _TellChild:
    """Writes the name of every kernel this process starts compiling to the child's stdin."""

    def __init__(self, proc: subprocess.Popen[bytes]) -> None:
        import numba.core.event as ev

        pipe = proc.stdin

        class _Listener(ev.Listener):
            def on_start(self, event: ev.Event) -> None:
                py_func = event.data["dispatcher"].py_func
                with contextlib.suppress(OSError, ValueError):  # the child has gone
                    if pipe is not None:
                        pipe.write(f"{py_func.__module__}.{py_func.__qualname__}\n".encode())
                        pipe.flush()

            def on_end(self, event: ev.Event) -> None:
                """Nothing to tell at the end: the child skips a kernel from its start on."""

        self._listener = _Listener()
        ev.register("numba:compile", self._listener)

    def close(self) -> None:
        import numba.core.event as ev

        ev.unregister("numba:compile", self._listener)


class _Parent:
    """In the child: what its parent said through stdin, read without blocking."""

    def __init__(self) -> None:
        self.fd = sys.stdin.fileno()
        os.set_blocking(self.fd, False)
        self.compiles: set[str] = set()  # the kernels the parent has started compiling
        self._rest = b""

    def compiling(self, k: Kernel) -> bool:
        """Whether the parent has started compiling ``k``; exit if the parent closed stdin."""
        while True:
            try:
                chunk = os.read(self.fd, 1 << 16)
            except BlockingIOError:  # nothing more for now
                break
            if not chunk:  # the parent closed its end: it is done, or gone
                os._exit(0)
            *lines, self._rest = (self._rest + chunk).split(b"\n")
            self.compiles.update(line.decode(errors="replace") for line in lines)
        return k.name in self.compiles


def _exit_with_parent(parent: int) -> None:
    """Exit at once when the parent process is gone (a daemon thread of the child)."""
    while os.getppid() == parent:
        time.sleep(0.2)
    os._exit(0)


def _background_main(manifest: str, parent_pid: int) -> None:
    """The child of :func:`start_background`: compile in the manifest's background order.

    Before each kernel it reads what the parent wrote: a kernel the parent has started
    compiling is passed over, and a closed pipe ends the child (so does the parent's death,
    seen by a thread, in the middle of a compilation).
    """
    import threading

    threading.Thread(target=_exit_with_parent, args=(parent_pid,), daemon=True).start()
    parent = _Parent()
    m = load_manifest(manifest)
    failures = compile_kernels([m.kernels[i] for i in m.background], skip=parent.compiling)
    sys.exit(1 if failures else 0)


# ----------------------------------------------------------------------------- recording
class CompileRecorder:
    """Records every compilation of a toolkit kernel in this process (a numba event listener).

    Use as a context manager around a run with an empty numba cache; then :meth:`kernels`.
    Compilations of numba's own helpers count in the self time of the kernel they were
    compiled for.
    """

    def __init__(self, package: str = "setfusion") -> None:
        self.package = package
        self._stack: list[list[Any]] = []  # [start, callees' time, callee indices]
        self._records: list[list[Any]] = []  # [name, args, start, self seconds, calls]
        self._t0: float | None = None
        self._listener: Any = None

    def __enter__(self) -> CompileRecorder:
        import numba.core.event as ev

        rec = self

        class _Listener(ev.Listener):
            def on_start(self, event: ev.Event) -> None:
                rec._stack.append([time.perf_counter(), 0.0, []])

            def on_end(self, event: ev.Event) -> None:
                rec._end(event.data["dispatcher"], event.data["args"])

        self._listener = _Listener()
        ev.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc: object) -> None:
        import numba.core.event as ev

        ev.unregister("numba:compile", self._listener)

    def _end(self, disp: Any, args: Sequence[Any]) -> None:
        t0, inner, calls = self._stack.pop()
        total = time.perf_counter() - t0
        if self._t0 is None or t0 < self._t0:
            self._t0 = t0
        name = f"{disp.py_func.__module__}.{disp.py_func.__qualname__}"
        if not name.startswith(self.package + "."):  # numba's helper: the caller's time
            if self._stack:
                self._stack[-1][1] += inner
                self._stack[-1][2].extend(calls)
            return
        self._records.append([name, tuple(encode_type(a) for a in args), t0, total - inner,
                              calls])
        if self._stack:
            self._stack[-1][1] += total
            self._stack[-1][2].append(len(self._records) - 1)

    def kernels(self) -> list[Kernel]:
        """The recorded compilations, in the order they started (callees after callers)."""
        order = sorted(range(len(self._records)), key=lambda i: self._records[i][2])
        index = {old: new for new, old in enumerate(order)}
        t0 = self._t0 or 0.0
        return [Kernel(r[0], r[1], r[2] - t0, r[3], tuple(sorted(index[c] for c in r[4])))
                for r in (self._records[i] for i in order)]


def toolkit_kernels(package: str = "setfusion") -> list[str]:
    """Every ``cache=True`` kernel defined in ``package`` (``module.function``), sorted."""
    from numba.core.dispatcher import Dispatcher

    pkg = importlib.import_module(package)
    names = set()
    for info in pkgutil.walk_packages(pkg.__path__, package + "."):
        mod = importlib.import_module(info.name)
        for obj in vars(mod).values():
            if isinstance(obj, Dispatcher) and obj.py_func.__module__ == info.name:
                names.add(f"{info.name}.{obj.py_func.__qualname__}")
    return sorted(names)


def write_manifest(path: str | Path, kernels: Sequence[Kernel], recorded: dict[str, Any],
                   ) -> Manifest:
    """Write the manifest of a recorded run (its schedule: :func:`background_order`)."""
    seen = {k.name for k in kernels}
    m = Manifest(tuple(kernels), tuple(background_order(kernels)),
                 tuple(n for n in toolkit_kernels() if n not in seen), recorded)
    Path(path).write_text(m.to_json(), encoding="utf-8")
    return m


def kernel_arity(k: Kernel) -> int:
    """Number of parameters of the kernel's Python function."""
    return len(inspect.signature(k.dispatcher().py_func).parameters)


# ----------------------------------------------------------------------------- the schedule
def simulate_cold_compile(kernels: Sequence[Kernel], order: Sequence[int], *,
                          lead: float = 0.0, speed: float = 1.0) -> float:
    """When a run finishes compiling, with a background process compiling ``order`` beside it.

    A model of the recorded run: it compiles its top-level kernels (those no other kernel
    called) at their recorded starts, shifted earlier by whatever it no longer compiles; each
    compilation first compiles the callees not yet cached, then the kernel itself. The
    background process starts ``lead`` s after the run's first compilation and compiles at
    ``speed`` times the run's pace, passing over the kernels the run has started compiling
    (:func:`background` tells it). A kernel is cached once either process has finished it;
    one that the run reaches while the background process is still compiling it is compiled
    again (numba's cache has no lock). Returns the end of the run's last compilation (s).
    """
    n = len(kernels)
    done = [float("inf")] * n  # when each kernel is cached
    started = [float("inf")] * n  # when the run started compiling it
    called = {c for k in kernels for c in k.calls}
    tops = [i for i in range(n) if i not in called]
    # the two processes advance alternately, the one behind first (the cache state they see
    # is that at their own clock)
    clocks = [0.0, lead]
    progs = [_run_program(kernels, tops, done, clocks, 0, started, gaps=True),
             _run_program(kernels, list(order), done, clocks, 1, started, speed=speed)]
    alive = [True, True]
    while any(alive):
        p = 0 if alive[0] and (not alive[1] or clocks[0] <= clocks[1]) else 1
        try:
            next(progs[p])
        except StopIteration:
            alive[p] = False
            if p == 0:
                break
    return clocks[0]


def _run_program(kernels: Sequence[Kernel], program: list[int], done: list[float],
                 clocks: list[float], me: int, started: list[float], *, gaps: bool = False,
                 speed: float = 1.0) -> Iterator[None]:
    """One process of :func:`simulate_cold_compile`; yields before each cache look-up."""
    orig_end = 0.0

    def compile_one(i: int, top: bool) -> Iterator[None]:
        yield  # look up i at this clock, after the other process caught up
        if done[i] <= clocks[me] or (me == 1 and top and started[i] <= clocks[me]):
            return
        if me == 0:
            started[i] = min(started[i], clocks[me])
        for c in kernels[i].calls:
            yield from compile_one(c, False)
        yield
        if done[i] <= clocks[me]:
            return
        clocks[me] += kernels[i].seconds / speed
        done[i] = min(done[i], clocks[me])

    for i in program:
        if gaps:  # the run's own work between its top-level compilations
            clocks[me] += max(0.0, kernels[i].start - orig_end)
            orig_end = kernels[i].start + _subtree_seconds(kernels, i)
        yield from compile_one(i, True)


def _subtree_seconds(kernels: Sequence[Kernel], i: int) -> float:
    return kernels[i].seconds + sum(_subtree_seconds(kernels, c) for c in kernels[i].calls)


_SCENARIOS = ((0.0, 1.0), (1.0, 1.0), (0.5, 0.8), (0.5, 1.25), (2.0, 0.7))
"""(lead s, speed) of the background process the schedule is tuned for: it may start late and
compile slower or faster than the run (another process's load)."""


def background_order(kernels: Sequence[Kernel]) -> list[int]:
    """A background compile order that ends the run's compilations early, in the model.

    Starts from the reverse of the run's order (callees before their caller) and improves it
    by moving one kernel at a time while the mean end of :func:`simulate_cold_compile` over a
    few leads and speeds of the background process (:data:`_SCENARIOS`) decreases.
    """
    n = len(kernels)

    def cost(order: list[int]) -> float:
        return sum(simulate_cold_compile(kernels, order, lead=a, speed=s)
                   for a, s in _SCENARIOS) / len(_SCENARIOS)

    best: list[int] = []
    seen: set[int] = set()

    def post(i: int) -> None:
        for c in reversed(kernels[i].calls):
            post(c)
        if i not in seen:
            seen.add(i)
            best.append(i)

    for i in reversed(range(n)):
        post(i)
    best_cost = cost(best)
    improved = True
    while improved:
        improved = False
        for i in range(n):
            for j in range(n):
                if i == j:
                    continue
                cand = best[:i] + best[i + 1:]
                cand.insert(j, best[i])
                c = cost(cand)
                if c < best_cost - 1e-9:
                    best, best_cost, improved = cand, c, True
    return best
