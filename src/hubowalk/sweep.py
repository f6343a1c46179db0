"""Sweeps: many seeded simulations, each a deterministic function of its plan, terrain, seed
and options, run serially, on local worker processes or on a Ray cluster, into one directory.

A sweep file (YAML, validated as strictly as a plan: file, line, key, nearest key)::

    name: rough ground              # optional
    plans: [../plans/forward_walk.yaml]   # relative to the sweep file
    seeds: 100                      # N (seeds 0..N-1) or a list
    roughness: [0.005, 0.01]        # metres, the random course's largest bump or pit
    disable: [[], [damping]]        # controller sets switched off, one run each
    enable: [[], [step_placement]]  # opt-in controller sets switched on, one run each
    options:                        # SimOptions fields; a list value is a grid axis
      control_period: 0.01
      damping_gains.gain_roll: [0.5, 1.0]   # or nested: damping_gains: {gain_roll: [...]}
    log: none                       # none | full (each run's MCAP in DIR/runs/)

The runs are the product plans x roughness x disable x enable x options x seeds (a sweep with
an ``enable:`` key gets an ``enabled`` column after ``disabled``; without one, none).
``DIR/results.csv``
gets one row per run (:data:`KEY_COLUMNS`, one column per option axis, :data:`METRIC_COLUMNS`)
appended as runs finish, each row written whole with one ``write`` and an ``fsync``: an
interrupted sweep keeps what finished, and running it again does only the runs still missing
(a truncated last line is dropped; runs that ended in an error are run again).
``DIR/summary.csv`` holds per group (plan, roughness, disabled, options) the success rate
``(runs - falls) / runs`` with its 95 % Wilson score interval (:func:`wilson`), and the
falls counted by their first cause (:func:`causes_text`, the keys of :mod:`hubowalk.falls`).
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import io
import math
import os
import signal
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import MISSING, Field, dataclass, fields, is_dataclass, replace
from typing import Any

import yaml

from .atomic import atomic_open
from .controllers import CONTROLLERS, OPT_IN
from .errors import HubowalkError, PlanError
from .plan import _Loader, _suggest
from .simulate import SimOptions

SWEEP_KEYS = ("name", "plans", "seeds", "roughness", "disable", "enable", "options", "log")
LOG_MODES = ("none", "full")
#: the columns that name a run (with the option axes after them)
KEY_COLUMNS = ("plan", "seed", "roughness", "disabled")
#: what a run measured; SI units (max_tilt in radians), empty when it does not apply
METRIC_COLUMNS = ("fell", "fall_time", "fall_cause", "distance", "end_error", "max_tilt",
                  "holds", "steps", "zmp_margin_p05", "sim_time", "wall_s", "log", "error")
GROUP_COLUMNS = ("plan", "roughness", "disabled")
SUMMARY_COLUMNS = ("runs", "falls", "success", "success_low", "success_high", "errors",
                   "fall_causes")
RESULTS = "results.csv"
SUMMARY = "summary.csv"
LOCK = ".sweep.lock"
#: SimOptions fields a sweep sets from its own keys, not from ``options:``
_OWN_KEYS = ("disable", "enable", "bumps", "seed", "roughness")
#: options given in degrees in the sweep file (radians in SimOptions)
DEGREE_OPTIONS = ("fall_tilt", "landing_gains.limit")
MAX_SEED = 2**63 - 1
#: how local workers start: forked on Linux (from a process that has the model loaded),
#: spawned elsewhere (macOS and Windows cannot fork safely)
START_METHOD = "fork" if sys.platform.startswith("linux") else "spawn"
MAX_RUNS = 10_000_000


class SweepError(PlanError):
    """A sweep file is unreadable, malformed or has a value out of range, or its directory
    cannot be used (locked by another sweep, written by a different sweep). Formatted like a
    plan's errors: ``file:line: key: reason``."""


class SweepAborted(HubowalkError):
    """The sweep could not go on (a worker process died); what finished is kept."""


def _field_default(f: Field) -> Any:
    """The default of a dataclass field (a new one from its factory for a mutable value)."""
    if f.default is not MISSING:
        return f.default
    if callable(f.default_factory):
        return f.default_factory()
    raise TypeError(f"field {f.name} has no default")


def _option_paths() -> dict[str, tuple[str, ...]]:
    """Dotted option name -> its path in :class:`SimOptions` (``damping_gains.gain_roll`` ->
    ``("damping_gains", "gain_roll")``), for every numeric field a sweep may set."""
    out: dict[str, tuple[str, ...]] = {}
    for f in fields(SimOptions):
        if f.name in _OWN_KEYS:
            continue
        default = _field_default(f)
        if is_dataclass(default):
            for g in fields(default):
                out[f"{f.name}.{g.name}"] = (f.name, g.name)
        else:
            out[f.name] = (f.name,)
    return out


#: every option a sweep may set or sweep over
OPTION_PATHS = _option_paths()
_OPTION_GROUPS = tuple(dict.fromkeys(p[0] for p in OPTION_PATHS.values() if len(p) == 2))


def num(x: float) -> str:
    """How a number is written in the CSV files: Python's shortest round-trip form, so that a
    row read back compares equal to the run it came from."""
    return repr(float(x))


# --------------------------------------------------------------------------- values

@dataclass(frozen=True)
class Run:
    """One simulation of a sweep. ``options`` pairs dotted option names with their values as
    the sweep file gives them (degrees for :data:`DEGREE_OPTIONS`)."""

    plan: str                   # the plan file's stem
    plan_path: str              # absolute
    seed: int
    roughness: float            # 0: flat ground (no random course)
    disabled: tuple[str, ...]
    options: tuple[tuple[str, float], ...] = ()
    #: the opt-in controllers switched on; None: the sweep has no ``enable:`` (no column)
    enabled: tuple[str, ...] | None = None

    @property
    def disabled_text(self) -> str:
        return "+".join(self.disabled) if self.disabled else "none"

    @property
    def enabled_text(self) -> str:
        return "+".join(self.enabled) if self.enabled else "none"

    def key(self) -> tuple[str, ...]:
        """The run's identity as its row in results.csv spells it."""
        on = () if self.enabled is None else (self.enabled_text,)
        return (self.plan, str(self.seed), num(self.roughness), self.disabled_text, *on,
                *(num(v) for _, v in self.options))

    def group(self) -> tuple[str, ...]:
        """The summary group: the key without the seed."""
        k = self.key()
        return (k[0], *k[2:])

    def file_name(self) -> str:
        """The run's MCAP under DIR/runs/ (``log: full``): its key, readable."""
        parts = [self.plan, f"seed{self.seed}", f"rough{num(self.roughness)}",
                 f"off-{self.disabled_text}"]
        if self.enabled is not None:
            parts.append(f"on-{self.enabled_text}")
        parts += [f"{k}={num(v)}" for k, v in self.options]   # exact: one file per run
        return "_".join(p.replace(os.sep, "-") for p in parts) + ".mcap"

    def sim_options(self) -> SimOptions:
        """The :class:`SimOptions` of this run.

        Raises:
            SimulationError: an option out of the simulator's range.
        """
        top: dict[str, Any] = {}
        nested: dict[str, dict[str, float]] = {}
        for key, value in self.options:
            v = math.radians(value) if key in DEGREE_OPTIONS else value
            path = OPTION_PATHS[key]
            if len(path) == 1:
                top[path[0]] = v
            else:
                nested.setdefault(path[0], {})[path[1]] = v
        for group, values in nested.items():
            top[group] = replace(_field_default(SimOptions.__dataclass_fields__[group]),
                                 **values)
        seeded = self.roughness > 0.0
        return SimOptions(disable=frozenset(self.disabled), enable=frozenset(self.enabled or ()),
                          seed=self.seed if seeded else None,
                          roughness=self.roughness if seeded else 0.0, **top)


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file (see the module doc)."""

    plans: tuple[tuple[str, str], ...]          # (stem, absolute path)
    seeds: tuple[int, ...]
    roughness: tuple[float, ...] = (0.0,)
    disable: tuple[tuple[str, ...], ...] = ((),)
    options: tuple[tuple[str, tuple[float, ...]], ...] = ()   # axes in the file's order
    log: str = "none"
    name: str | None = None
    source: str | None = None
    text: str = ""
    #: opt-in controller sets switched on, one run each; None: no ``enable:`` key
    enable: tuple[tuple[str, ...], ...] | None = None

    @property
    def option_columns(self) -> tuple[str, ...]:
        return tuple(k for k, _ in self.options)

    @property
    def key_columns(self) -> tuple[str, ...]:
        """:data:`KEY_COLUMNS`, then ``enabled`` when the sweep has an ``enable:`` key."""
        return KEY_COLUMNS if self.enable is None else (*KEY_COLUMNS, "enabled")

    @property
    def group_columns(self) -> tuple[str, ...]:
        """:data:`GROUP_COLUMNS`, then ``enabled`` when the sweep has an ``enable:`` key."""
        return GROUP_COLUMNS if self.enable is None else (*GROUP_COLUMNS, "enabled")

    @property
    def result_columns(self) -> tuple[str, ...]:
        return (*self.key_columns, *self.option_columns, *METRIC_COLUMNS)

    @property
    def summary_columns(self) -> tuple[str, ...]:
        return (*self.group_columns, *self.option_columns, *SUMMARY_COLUMNS)

    def __len__(self) -> int:
        n = len(self.plans) * len(self.seeds) * len(self.roughness) * len(self.disable)
        n *= 1 if self.enable is None else len(self.enable)
        for _, values in self.options:
            n *= len(values)
        return n

    def _option_grid(self) -> Iterator[tuple[tuple[str, float], ...]]:
        combos: list[tuple[tuple[str, float], ...]] = [()]
        for key, values in self.options:
            combos = [c + ((key, v),) for c in combos for v in values]
        return iter(combos)

    def runs(self) -> list[Run]:
        """Every run, in a fixed order: plan, roughness, disabled set, enabled set, options,
        seed."""
        out = []
        enable: tuple[tuple[str, ...] | None, ...] = (None,) if self.enable is None \
            else self.enable
        for name, path in self.plans:
            for r in self.roughness:
                for off in self.disable:
                    for on in enable:
                        for opts in self._option_grid():
                            out += [Run(name, path, s, r, off, opts, on) for s in self.seeds]
        return out


# --------------------------------------------------------------------------- the sweep file

class _SweepLoader(_Loader):
    def error(self, reason: str, node: yaml.Node | None, where: str | None) -> SweepError:
        exc = super().error(reason, node, where)
        return SweepError(exc.reason, exc.path, exc.line, exc.where)


def _items(ld: _SweepLoader, node: yaml.Node, where: str) -> list[yaml.Node]:
    """A list, or one value standing for a list of one."""
    if isinstance(node, yaml.SequenceNode):
        if not node.value:
            raise ld.error("must not be an empty list", node, where)
        return list(node.value)
    return [node]


def _number_in(ld: _SweepLoader, node: yaml.Node, where: str, lo: float, hi: float,
               unit: str) -> float:
    value = ld.number(node, where)
    if not lo <= value <= hi:
        raise ld.error(f"{value:g} is out of range [{lo:g}, {hi:g}] {unit}".rstrip(), node,
                       where)
    return value


def _seeds(ld: _SweepLoader, node: yaml.Node) -> tuple[int, ...]:
    def whole(n: yaml.Node, where: str, lo: int) -> int:
        value = ld.scalar(n, where)
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= MAX_SEED:
            raise ld.error(f"must be a whole number from {lo}, got {value!r}", n, where)
        return value

    if isinstance(node, yaml.SequenceNode):
        if not node.value:
            raise ld.error("must not be an empty list", node, "seeds")
        seeds = []
        for i, n in enumerate(node.value):
            s = whole(n, f"seeds[{i}]", 0)
            if s in seeds:
                raise ld.error(f"seed {s} given twice", n, f"seeds[{i}]")
            seeds.append(s)
        return tuple(seeds)
    n = whole(node, "seeds", 1)
    if n > MAX_RUNS:
        raise ld.error(f"at most {MAX_RUNS} seeds", node, "seeds")
    return tuple(range(n))


def _disable(ld: _SweepLoader, node: yaml.Node, key: str = "disable",
             names_ok: tuple[str, ...] = CONTROLLERS) -> tuple[tuple[str, ...], ...]:
    """The controller sets of ``disable:`` (any controller) or of ``enable:`` (``key``,
    ``names_ok``: the opt-in ones), each in the registry's order."""
    sets: list[tuple[str, ...]] = []
    for i, entry in enumerate(_items(ld, node, key)):
        where = f"{key}[{i}]"
        names: set[str] = set()
        members = entry.value if isinstance(entry, yaml.SequenceNode) else [entry]
        for j, n in enumerate(members):
            w = f"{where}[{j}]" if isinstance(entry, yaml.SequenceNode) else where
            value = ld.scalar(n, w)
            if value not in names_ok:
                if value in CONTROLLERS:
                    raise ld.error(f"{value!r} is not an opt-in controller (opt-in: "
                                   f"{', '.join(names_ok) or 'none'})", n, w)
                close = _suggest(str(value), names_ok).replace("unknown key",
                                                               "unknown controller")
                raise ld.error(f"{value!r}: {close}", n, w)
            names.add(value)
        off = tuple(c for c in CONTROLLERS if c in names)
        if off in sets:
            raise ld.error("this set of controllers is given twice", entry, where)
        sets.append(off)
    return tuple(sets)


def _options(ld: _SweepLoader, node: yaml.Node) -> tuple[tuple[str, tuple[float, ...]], ...]:
    flat: list[tuple[str, yaml.Node, yaml.Node]] = []
    known = (*OPTION_PATHS, *_OPTION_GROUPS)
    for key, knode, vnode in ld.mapping(node, "options"):
        where = f"options.{key}"
        if key in _OPTION_GROUPS:
            members = tuple(k.split(".", 1)[1] for k in OPTION_PATHS if k.startswith(key + "."))
            for sub, sknode, svnode in ld.mapping(vnode, where):
                if sub not in members:
                    raise ld.error(_suggest(sub, members), sknode, f"{where}.{sub}")
                flat.append((f"{key}.{sub}", sknode, svnode))
        elif key in OPTION_PATHS:
            flat.append((key, knode, vnode))
        elif key in _OWN_KEYS:
            own = {"disable": "disable:", "enable": "enable:", "seed": "seeds:",
                   "roughness": "roughness:",
                   "bumps": "the plans' terrain:"}[key]
            raise ld.error(f"is set by the sweep's {own}, not an option", knode, where)
        else:
            raise ld.error(_suggest(key, known), knode, where)
    axes: list[tuple[str, tuple[float, ...]]] = []
    for key, knode, vnode in flat:
        where = f"options.{key}"
        if key in (k for k, _ in axes):
            raise ld.error("option given twice", knode, where)
        values = []
        for i, n in enumerate(_items(ld, vnode, where)):
            w = f"{where}[{i}]" if isinstance(vnode, yaml.SequenceNode) else where
            v = ld.number(n, w)
            if v in values:
                raise ld.error(f"{v:g} given twice", n, w)
            values.append(v)
        axes.append((key, tuple(values)))
    return tuple(axes)


def parse_sweep(text: str, path: str | None = None) -> Sweep:
    """Parse and validate a sweep file given as text (plan paths relative to ``path``).

    Raises:
        SweepError: naming ``path``, the line and the key of the first problem.
    """
    ld = _SweepLoader(text, path)
    try:
        root = ld.root()
    except PlanError as exc:
        raise SweepError(exc.reason, exc.path, exc.line, exc.where) from None
    if root is None:
        raise SweepError("the sweep file is empty (it needs plans: and seeds:)", path)
    top: dict[str, tuple[yaml.Node, yaml.Node]] = {}
    for key, knode, vnode in ld.mapping(root, None):
        if key not in SWEEP_KEYS:
            raise ld.error(_suggest(key, SWEEP_KEYS), knode, key)
        top[key] = (knode, vnode)
    for key in ("plans", "seeds"):
        if key not in top:
            raise SweepError(f"the sweep has no {key}: key", path, root.start_mark.line + 1,
                             key)
    base = os.path.dirname(os.path.abspath(path)) if path else os.getcwd()
    kwargs: dict[str, Any] = {"source": path, "text": text}

    if "name" in top:
        value = ld.scalar(top["name"][1], "name")
        if not isinstance(value, str) or not value.strip():
            raise ld.error(f"must be a text, got {value!r}", top["name"][1], "name")
        kwargs["name"] = value

    plans: list[tuple[str, str]] = []
    pnode = top["plans"][1]
    for i, n in enumerate(_items(ld, pnode, "plans")):
        where = f"plans[{i}]" if isinstance(pnode, yaml.SequenceNode) else "plans"
        value = ld.scalar(n, where)
        if not isinstance(value, str) or not value.strip():
            raise ld.error(f"must be the path of a plan file, got {value!r}", n, where)
        full = os.path.normpath(os.path.join(base, os.path.expanduser(value)))
        if not os.path.isfile(full):
            raise ld.error(f"{value}: no such plan file" +
                           ("" if path is None else " (paths are relative to the sweep file)"),
                           n, where)
        stem = os.path.splitext(os.path.basename(full))[0]
        if stem in (s for s, _ in plans):
            raise ld.error(f"a second plan named {stem!r} (the plan column is the file's "
                           "name, so it must be unique)", n, where)
        plans.append((stem, full))
    kwargs["plans"] = tuple(plans)
    kwargs["seeds"] = _seeds(ld, top["seeds"][1])

    if "roughness" in top:
        rnode = top["roughness"][1]
        levels = []
        for i, n in enumerate(_items(ld, rnode, "roughness")):
            where = f"roughness[{i}]" if isinstance(rnode, yaml.SequenceNode) else "roughness"
            v = _number_in(ld, n, where, 0.0, 0.2, "m")
            if v in levels:
                raise ld.error(f"{v:g} given twice", n, where)
            levels.append(v)
        kwargs["roughness"] = tuple(levels)
    if "disable" in top:
        kwargs["disable"] = _disable(ld, top["disable"][1])
    if "enable" in top:
        kwargs["enable"] = _disable(ld, top["enable"][1], "enable", OPT_IN)
    if "options" in top:
        kwargs["options"] = _options(ld, top["options"][1])
    if "log" in top:
        value = ld.scalar(top["log"][1], "log")
        if value not in LOG_MODES:
            raise ld.error(f"must be 'none' or 'full', got {value!r}", top["log"][1], "log")
        kwargs["log"] = value
    sweep = Sweep(**kwargs)
    if len(sweep) > MAX_RUNS:
        raise SweepError(f"{len(sweep)} runs is more than {MAX_RUNS}", path)
    return sweep


def load_sweep(path: str | os.PathLike) -> Sweep:
    """Read and validate a sweep file.

    Raises:
        SweepError: the file is missing or unreadable, or the sweep is invalid.
    """
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except FileNotFoundError:
        raise SweepError("no such file", path) from None
    except IsADirectoryError:
        raise SweepError("is a directory, not a sweep file", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SweepError(f"cannot read: {exc}", path) from None
    return parse_sweep(text, path)


# --------------------------------------------------------------------------- one run (worker)

@dataclass(frozen=True)
class Task:
    """What a worker needs for one run: the run, the plan's text (workers on other machines
    need not see the file), and where its MCAP goes (``log: full``)."""

    run: Run
    plan_text: str | None
    plan_problem: str | None = None      # the plan file could not be read
    log_path: str | None = None          # write the MCAP here
    log_bytes: bool = False              # or return it (a Ray worker on another node)


#: per worker process: models by their MJCF path, plans by (path, text)
_MODELS: dict[str, Any] = {}
_PLANS: dict[tuple[str, str], Any] = {}


def init_worker(close_fds: Sequence[int] = ()) -> None:
    """Start a local worker: leave Ctrl-C to the parent (which stops the workers), die with
    the parent (Linux: a parent killed with -9 leaves no worker behind), close what it
    inherited of the parent's files (``close_fds``: the directory's lock and results), and load
    the built-in model once (a forked worker has it from the parent already)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    for fd in close_fds:
        try:
            os.close(fd)
        except OSError:
            pass
    _model("khr3", os.getcwd())


def preload(tasks: Iterable[Task]) -> None:
    """Load the models and check the plans of ``tasks`` in this process, so that forked
    workers start with them (each plan checked once, not once per worker)."""
    for task in tasks:
        if task.plan_problem is None and task.plan_text is not None:
            try:
                _plan(task.run.plan_path, task.plan_text)
            except HubowalkError:
                pass


def _model(spec: str, base: str):
    """The robot model ``spec`` names (relative to ``base``), loaded once per process."""
    from .model import RobotModel, resolve_model

    key = resolve_model(spec, base)
    if key not in _MODELS:
        _MODELS[key] = RobotModel.load(key)
    return _MODELS[key]


def _plan(path: str, text: str):
    """(plan, model, planned final pelvis xy), checked once per worker: an unreachable plan
    is refused as ``hubowalk simulate`` refuses it."""
    key = (path, text)
    if key not in _PLANS:
        from .gait import PELVIS, generate
        from .joints import gait_config, plan_joints
        from .plan import parse_plan

        try:
            plan = parse_plan(text, path)
            model = _model(plan.model, os.path.dirname(path))
            traj = generate(plan, config=gait_config(plan, model))
            plan_joints(model, traj)
            _PLANS[key] = (plan, model, traj.pos[-1, PELVIS:PELVIS + 2].copy())
        except HubowalkError as exc:
            _PLANS[key] = exc
    got = _PLANS[key]
    if isinstance(got, Exception):
        raise got
    return got


def _empty_row(run: Run) -> dict[str, str]:
    k = run.key()
    row = dict(zip(KEY_COLUMNS, k[:4]))
    if run.enabled is not None:
        row["enabled"] = k[4]
    row.update({k: num(v) for k, v in run.options})
    row.update({c: "" for c in METRIC_COLUMNS})
    return row


def execute(task: Task) -> tuple[dict[str, str], bytes | None]:
    """Simulate one run: its results.csv row (strings) and, when asked, its MCAP's bytes.

    Never raises for a run that cannot run: the row's ``error`` says why."""
    run = task.run
    row = _empty_row(run)
    t0 = time.perf_counter()
    blob = None
    try:
        if task.plan_problem is not None:
            raise HubowalkError(task.plan_problem)
        plan, model, end_xy = _plan(run.plan_path, task.plan_text or "")
        options = run.sim_options()
        from .simulate import Simulator

        keep = task.log_path is not None or task.log_bytes
        result = Simulator(plan, model, options).run(log="full" if keep else "none")
        if result.interrupted:          # Ctrl-C in this process: the run is not done
            raise KeyboardInterrupt
        s = result.summary()
        fall = next((e for e in result.events if e.kind == "fall"), None)
        pel = result.log["pelvis"]
        end = float(math.hypot(pel[-1, 0] - end_xy[0], pel[-1, 1] - end_xy[1])) \
            if len(pel) else math.nan
        row.update(fell="1" if result.fell else "0",
                   fall_time=num(fall.t) if fall else "", fall_cause=fall.detail if fall else "",
                   distance=num(s["distance"]), end_error=num(end), max_tilt=num(s["max_tilt"]),
                   holds=str(int(s["landing_holds"])), steps=str(int(s["steps"])),
                   zmp_margin_p05=num(s["zmp_margin_p05"]), sim_time=num(s["sim_time"]))
        if keep:
            blob = _write_log(result, task.log_path)
            row["log"] = os.path.join("runs", run.file_name())
    except HubowalkError as exc:
        row = _empty_row(run)
        row["error"] = _one_line(str(exc))
    except Exception as exc:
        row = _empty_row(run)
        row["error"] = _one_line(f"{type(exc).__name__}: {exc}")
    row["wall_s"] = num(round(time.perf_counter() - t0, 4))
    return row, blob


def _one_line(text: str) -> str:
    return " ".join(text.split()) or "error"


def _write_log(result, path: str | None) -> bytes | None:
    """The run's MCAP, as ``hubowalk simulate`` writes it: to ``path``, or (None) to a
    temporary file whose bytes are returned."""
    import tempfile

    from .mcaplog import LogWriter
    from .simlog import write_simulation

    tmpdir = None
    if path is None:
        tmpdir = tempfile.mkdtemp(prefix="hubowalk-run-")
        target = os.path.join(tmpdir, "run.mcap")
    else:
        target = path
    log = LogWriter(target)
    try:
        write_simulation(log, result)
    except BaseException:
        log.close(keep=False)
        raise
    log.close(keep=True)
    if tmpdir is None:
        return None
    try:
        with open(target, "rb") as fh:
            return fh.read()
    finally:
        os.unlink(target)
        os.rmdir(tmpdir)


# --------------------------------------------------------------------------- results files

class ResultsFile:
    """DIR/results.csv, appended one whole, fsynced line per finished run."""

    def __init__(self, path: str, columns: Sequence[str]) -> None:
        self.path = path
        self.columns = tuple(columns)
        self.rows: list[dict[str, str]] = []
        self.dropped_partial = False
        self.retried = 0
        self._open()

    def _open(self) -> None:
        existing = os.path.exists(self.path) and os.path.getsize(self.path) > 0
        if existing:
            self._resume()
        else:
            with open(self.path, "w", encoding="utf-8", newline="") as fh:
                fh.write(self._line(self.columns))
                fh.flush()
                os.fsync(fh.fileno())
        self.fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)

    def _line(self, values: Iterable[str]) -> str:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(list(values))
        return buf.getvalue()

    def _resume(self) -> None:
        with open(self.path, "rb") as fh:
            data = fh.read()
        cut = data.rfind(b"\n") + 1
        if cut < len(data):             # a line cut short by a kill: the run is not done
            self.dropped_partial = True
            data = data[:cut]
        text = data.decode("utf-8", errors="replace")
        reader = csv.reader(io.StringIO(text))
        header = next(reader, None)
        if header is None:
            raise SweepError("has no header line; remove it to start the sweep afresh",
                             self.path)
        if tuple(header) != self.columns:
            raise SweepError("was written by a sweep with other columns (other options); "
                             "use another -o DIR", self.path)
        kept, errors = [], 0
        for values in reader:
            if len(values) != len(self.columns):
                continue
            row = dict(zip(self.columns, values))
            if row["error"]:
                errors += 1
                continue
            kept.append(row)
        self.retried = errors
        self.rows = kept
        if errors or self.dropped_partial:
            # keep only whole, successful rows (the others run again): a new file, renamed in
            with atomic_open(self.path, "w", encoding="utf-8", newline="") as fh:
                fh.write(self._line(self.columns))
                for row in kept:
                    fh.write(self._line(row[c] for c in self.columns))

    def append(self, row: dict[str, str]) -> None:
        os.write(self.fd, self._line(row[c] for c in self.columns).encode("utf-8"))
        os.fsync(self.fd)
        self.rows.append(row)

    def close(self) -> None:
        os.close(self.fd)


def row_key(row: dict[str, str], sweep: Sweep) -> tuple[str, ...]:
    return tuple(row[c] for c in (*sweep.key_columns, *sweep.option_columns))


class DirLock:
    """An exclusive ``fcntl.flock`` on DIR/.sweep.lock for as long as a sweep writes there
    (the kernel drops it when the process ends, however it ends)."""

    def __init__(self, directory: str) -> None:
        self.path = os.path.join(directory, LOCK)
        self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            other = os.pread(self.fd, 64, 0).decode(errors="replace").strip()
            os.close(self.fd)
            raise SweepError("another sweep is writing into this directory"
                             + (f" (process {other})" if other else "")
                             + "; wait for it to end or choose another -o DIR",
                             directory) from None
        os.ftruncate(self.fd, 0)
        os.pwrite(self.fd, str(os.getpid()).encode(), 0)

    def release(self) -> None:
        os.ftruncate(self.fd, 0)
        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)


# --------------------------------------------------------------------------- summary

def wilson(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (scipy's ``binomtest``)::

        (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n),   p = k/n

    with ``z`` the normal quantile of ``(1 + confidence) / 2`` (1.96 for 95 %); NaN for
    ``n = 0``."""
    if n == 0:
        return math.nan, math.nan
    from scipy.stats import binomtest

    ci = binomtest(successes, n).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def summarize(sweep: Sweep, rows: Iterable[dict[str, str]]) -> list[dict[str, str]]:
    """Per group (plan, roughness, disabled, options), in the sweep's order: runs (that ran),
    falls, success = (runs - falls) / runs and its 95 % Wilson interval, errors, and the falls
    by first cause (``fall_causes``, :func:`causes_text`)."""
    groups: dict[tuple[str, ...], list[int]] = {}
    causes: dict[tuple[str, ...], Counter[str]] = {}
    for run in sweep.runs():
        groups.setdefault(run.group(), [0, 0, 0])
        causes.setdefault(run.group(), Counter())
    for row in rows:
        k = row_key(row, sweep)
        g = groups.get((k[0], *k[2:]))
        if g is None:
            continue
        if row["error"]:
            g[2] += 1
        else:
            g[0] += 1
            if row["fell"] == "1":
                g[1] += 1
                causes[(k[0],) + tuple(k[2:])][fall_cause_key(row["fall_cause"])] += 1
    out = []
    names = (*sweep.group_columns, *sweep.option_columns)
    for key, (n, falls, errors) in groups.items():
        lo, hi = wilson(n - falls, n)
        out.append({**dict(zip(names, key)), "runs": str(n), "falls": str(falls),
                    "success": num((n - falls) / n) if n else num(math.nan),
                    "success_low": num(lo), "success_high": num(hi), "errors": str(errors),
                    "fall_causes": causes_text(causes[key])})
    return out


def fall_cause_key(detail: str) -> str:
    """The cause a fall is counted under: its fall event's key, the text before the first
    colon (``"bump landing: pitched back after ..."`` -> ``"bump landing"``, see
    :mod:`hubowalk.falls`); ``"unknown"`` for an empty one."""
    key = detail.split(":", 1)[0].strip()
    return key or "unknown"


def causes_text(counts: Counter[str]) -> str:
    """Falls by cause, most first (ties by name): ``"pit landing 3; bump landing 2"``;
    empty for no falls."""
    return "; ".join(f"{k} {n}" for k, n in sorted(counts.items(), key=lambda kv: (-kv[1],
                                                                                  kv[0])))


def write_summary(path: str, columns: Sequence[str], rows: list[dict[str, str]]) -> None:
    """Write summary.csv whole (a temporary file renamed into place)."""
    with atomic_open(path, "w", encoding="utf-8", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(columns)
        for row in rows:
            w.writerow([row[c] for c in columns])


# --------------------------------------------------------------------------- running

@dataclass
class Outcome:
    """What a sweep did: the rows of its runs, its summary, how many runs it skipped (done
    before) and ran, and how many of its rows are errors."""

    rows: list[dict[str, str]]
    summary: list[dict[str, str]]
    skipped: int
    ran: int
    errors: int
    interrupted: bool = False


class Reporter:
    """Hooks for a progress display (the CLI's rich bar); these do nothing."""

    def start(self, total: int, skipped: int, retried: int, todo: int, where: str) -> None:
        """What is to do (called before any worker exists)."""

    def begin(self) -> None:
        """The workers exist: the runs start (a display may start its thread now)."""

    def done(self, row: dict[str, str]) -> None:
        pass

    def close(self) -> None:
        pass


class _CtrlC:
    """Ctrl-C (SIGINT) as ``KeyboardInterrupt``, held back while a finished run is recorded
    (its MCAP, its row, the count) and raised after. Installed only over Python's default
    handler, in the main thread."""

    def __init__(self) -> None:
        self.inside = self.pending = self.installed = False

    def _handler(self, signum, frame) -> None:
        if self.inside:
            self.pending = True
        else:
            raise KeyboardInterrupt

    def install(self) -> None:
        import threading

        if threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            signal.signal(signal.SIGINT, self._handler)
            self.installed = True

    def uninstall(self) -> None:
        if self.installed:
            signal.signal(signal.SIGINT, signal.default_int_handler)
            self.installed = False

    @contextlib.contextmanager
    def held(self) -> Iterator[None]:
        self.inside = True
        try:
            yield
        finally:
            self.inside = False
            if self.pending:
                self.pending = False
                raise KeyboardInterrupt


def _serial(tasks: list[Task], sink: Callable[[Task, tuple], None],
            ready: Callable[[], None]) -> None:
    ready()
    for task in tasks:
        sink(task, execute(task))


def _local(tasks: list[Task], sink: Callable[[Task, tuple], None], workers: int,
           ready: Callable[[], None], close_fds: Sequence[int] = ()) -> None:
    """Worker processes, at most two runs queued per worker so that Ctrl-C leaves little to
    cancel. On Linux they are forked from this process once it has loaded the model and
    checked the plans (a worker starts in milliseconds, not the second that importing MuJoCo
    and loading the model take); elsewhere spawned. ``ready`` is called once they exist (a
    progress bar's thread must start after a fork, not before)."""
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    fork = START_METHOD == "fork"
    if fork:
        _model("khr3", os.getcwd())
        preload({t.run.plan_path: t for t in tasks}.values())
    pool = ProcessPoolExecutor(max_workers=workers, initializer=init_worker,
                               initargs=(tuple(close_fds),),
                               mp_context=multiprocessing.get_context(START_METHOD))
    pending: dict[Any, Task] = {}
    queue = iter(tasks)
    clean = False
    try:
        def fill() -> None:
            while len(pending) < 2 * workers:
                task = next(queue, None)
                if task is None:
                    return
                pending[pool.submit(execute, task)] = task

        fill()                  # forks every worker (Python >= 3.11 with fork: all at once)
        ready()
        while pending:
            done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
            for fut in done:
                task = pending.pop(fut)
                try:
                    got = fut.result()
                except BrokenProcessPool:
                    raise SweepAborted(f"a worker process died; the {len(pending) + 1} runs in "
                                       "flight are lost (the finished ones are kept): run the "
                                       "same command again") from None
                sink(task, got)
            fill()
        clean = True
    finally:
        if clean:
            pool.shutdown(wait=True)
        else:
            procs = list(getattr(pool, "_processes", {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for p in procs:
                if p.is_alive():
                    p.terminate()
            for p in procs:
                p.join(5)


def _ray(tasks: list[Task], sink: Callable[[Task, tuple], None], address: str,
         workers: int | None, ready: Callable[[], None]) -> None:
    """Ray tasks, one CPU each (``address`` 'auto': a local Ray of ``workers`` CPUs, else the
    cluster at ``address``); a task lost with its node is retried by Ray."""
    try:
        import ray
    except ImportError:
        raise SweepError("--ray needs Ray: pip install 'hubowalk[ray]'") from None
    import logging

    started = not ray.is_initialized()
    if started:
        kw: dict[str, Any] = dict(include_dashboard=False, log_to_driver=False,
                                  logging_level=logging.ERROR, configure_logging=False)
        try:
            if address == "auto":
                # "local": a new Ray on this machine even when one runs here already
                ray.init(address="local", num_cpus=workers or os.cpu_count(), **kw)
            else:
                ray.init(address=address, **kw)
        except Exception as exc:
            raise SweepError(f"--ray {address}: cannot start or join Ray: "
                             f"{_one_line(str(exc))}") from None
    remote = ray.remote(num_cpus=1, max_retries=3)(execute)
    slots = max(1, int(ray.cluster_resources().get("CPU", 1)))
    pending: dict[Any, Task] = {}
    queue = iter(tasks)
    ready()
    try:
        def fill() -> None:
            while len(pending) < 2 * slots:
                task = next(queue, None)
                if task is None:
                    return
                pending[remote.remote(task)] = task

        fill()
        while pending:
            finished, _ = ray.wait(list(pending), num_returns=1)
            for ref in finished:
                task = pending.pop(ref)
                try:
                    got = ray.get(ref)
                except Exception as exc:
                    row = _empty_row(task.run)
                    row["error"] = _one_line(f"Ray: {type(exc).__name__}: {exc}")[:500]
                    got = (row, None)
                sink(task, got)
            fill()
    finally:
        for ref in pending:
            try:
                ray.cancel(ref, force=True)
            except Exception:
                pass
        if started:
            ray.shutdown()


def run_sweep(sweep: Sweep, out_dir: str, workers: int | None = None, ray: str | None = None,
              reporter: Reporter | None = None) -> Outcome:
    """Run the runs of ``sweep`` not yet in ``out_dir``/results.csv and summarize them all.

    ``workers``: local worker processes (default one per core; 1: in this process) or, with
    ``ray='auto'``, the CPUs of the local Ray; ``ray``: None, 'auto' or a cluster address.
    ``KeyboardInterrupt`` stops the workers; the outcome then says ``interrupted`` (the rows
    and the summary hold what finished).

    Raises:
        SweepError: the directory cannot be used (locked, another sweep's results).
        SweepAborted: a worker process died.
    """
    reporter = reporter or Reporter()
    try:
        os.makedirs(out_dir, exist_ok=True)
        if sweep.log == "full":
            os.makedirs(os.path.join(out_dir, "runs"), exist_ok=True)
    except OSError as exc:
        raise SweepError(f"cannot make the directory: {exc.strerror}", out_dir) from None
    lock = DirLock(out_dir)
    try:
        results = ResultsFile(os.path.join(out_dir, RESULTS), sweep.result_columns)
        try:
            return _run_locked(sweep, out_dir, results, workers, ray, reporter, lock.fd)
        finally:
            results.close()
    finally:
        lock.release()


def _run_locked(sweep: Sweep, out_dir: str, results: ResultsFile, workers: int | None,
                ray: str | None, reporter: Reporter, lock_fd: int) -> Outcome:
    with open(os.path.join(out_dir, "sweep.yaml"), "w", encoding="utf-8") as fh:
        fh.write(sweep.text)            # the record of what ran (the latest sweep file)
    runs = sweep.runs()
    done = {row_key(r, sweep) for r in results.rows}
    todo = [r for r in runs if r.key() not in done]
    skipped = len(runs) - len(todo)
    texts: dict[str, tuple[str | None, str | None]] = {}
    for _, path in sweep.plans:
        try:
            with open(path, encoding="utf-8") as fh:
                texts[path] = (fh.read(), None)
        except (OSError, UnicodeDecodeError) as exc:
            texts[path] = (None, f"{path}: cannot read: {exc}")
    local_logs = sweep.log == "full" and ray is None
    tasks = [Task(r, *texts[r.plan_path],
                  log_path=os.path.join(out_dir, "runs", r.file_name()) if local_logs else None,
                  log_bytes=sweep.log == "full" and ray is not None) for r in todo]
    n_workers = workers or os.cpu_count() or 1
    where = (f"Ray ({ray})" if ray else "this process" if n_workers == 1 or len(tasks) <= 1
             else f"{min(n_workers, len(tasks))} worker processes")
    reporter.start(len(runs), skipped, results.retried, len(tasks), where)
    ran = 0

    ctrl_c = _CtrlC()

    def sink(task: Task, got: tuple) -> None:
        nonlocal ran
        row, blob = got
        with ctrl_c.held():         # a finished run is recorded whole, and counted
            if blob is not None:
                with atomic_open(os.path.join(out_dir, "runs", task.run.file_name()),
                                 "wb") as fh:
                    fh.write(blob)
            results.append(row)
            ran += 1
        reporter.done(row)

    interrupted = False
    try:
        ctrl_c.install()
        if not tasks:
            pass
        elif ray is not None:
            _ray(tasks, sink, ray, workers, reporter.begin)
        elif n_workers == 1 or len(tasks) == 1:
            _serial(tasks, sink, reporter.begin)
        else:
            _local(tasks, sink, min(n_workers, len(tasks)), reporter.begin,
                   close_fds=(results.fd, lock_fd))
    except KeyboardInterrupt:
        interrupted = True
    finally:
        ctrl_c.uninstall()
        reporter.close()
        keys = {r.key() for r in runs}
        rows = [r for r in results.rows if row_key(r, sweep) in keys]
        summary = summarize(sweep, rows)
        write_summary(os.path.join(out_dir, SUMMARY), sweep.summary_columns, summary)
    return Outcome(rows=rows, summary=summary, skipped=skipped, ran=ran,
                   errors=sum(1 for r in rows if r["error"]), interrupted=interrupted)
