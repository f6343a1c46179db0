"""Step plans: YAML to validated, frozen :class:`Step` and :class:`Plan` values.

The plan format is fixed in docs/interfaces.md; this module is the one place where its defaults
and ranges live (:data:`STEP_KEYS`, :data:`PLAN_KEYS`). Parsing is strict: every key must be
known, every value a number in range, and an error names the file, the line and the key
(and suggests the nearest key for a typo).

YAML angles are degrees; a :class:`Step` holds radians (SI inside).
"""

from __future__ import annotations

import difflib
import math
import os
import re
import stat
from dataclasses import dataclass, field, fields, replace
from typing import Any, Literal

import yaml

from .errors import PlanError
from .terrain import Bump, BumpError

Side = Literal["left", "right"]
#: ``pelvis:``: the paper's eqs. (1)-(4) as printed, or the same closed forms with the free
#: speeds chosen for balance (:mod:`hubowalk.balance`)
PelvisMode = Literal["paper", "balanced"]
PELVIS_MODES = ("paper", "balanced")


@dataclass(frozen=True)
class KeySpec:
    """Unit, default, and allowed range of one numeric plan key (bounds inclusive unless
    the ``*_open`` flag says otherwise). ``default=None`` means derived (see ``doc``)."""

    unit: str
    default: float | None
    lo: float
    hi: float
    doc: str
    lo_open: bool = False
    hi_open: bool = False
    degrees: bool = False
    #: a non-zero magnitude below this is refused (a denormal double support, 5e-324, would
    #: turn later divisions into overflows); 0: any value in range
    resolution: float = 0.0

    def check(self, value: float) -> str | None:
        """None when ``value`` is in range, else the reason it is not."""
        if value != 0.0 and abs(value) < self.resolution:
            return (f"{value!r} is too small to mean anything (write 0, or at least "
                    f"{self.resolution:g})")
        lo_ok = value > self.lo if self.lo_open else value >= self.lo
        hi_ok = value < self.hi if self.hi_open else value <= self.hi
        if lo_ok and hi_ok:
            return None
        lb = "(" if self.lo_open else "["
        hb = ")" if self.hi_open else "]"
        unit = f" {self.unit}" if self.unit not in ("1", "") else ""
        return f"{value:g} is out of range {lb}{self.lo:g}, {self.hi:g}{hb}{unit}"


#: Step keys: what they mean, their defaults and ranges. The single source of truth.
STEP_KEYS: dict[str, KeySpec] = {
    "period": KeySpec("s", 0.8, 0.2, 5.0,
                      "one step: the swing plus the double support that follows it"),
    "dsp_ratio": KeySpec("1", 0.05, 0.0, 0.9, "fraction of the period in double support",
                         resolution=1e-6),
    "stride": KeySpec("m", 0.0, -0.4, 0.6,
                      "the paper's f: landing of the swing ankle ahead of the support ankle"),
    "side": KeySpec("m", 0.0, -0.08, 0.3,
                    "lateral landing offset beyond the nominal foot spacing "
                    "(positive: away from the support foot)"),
    "turn": KeySpec("deg", 0.0, -45.0, 45.0,
                    "heading change of the landing foot (positive: to the left)",
                    degrees=True),
    "sway": KeySpec("m", None, 0.0, 0.15,
                    "Sy: peak pelvis displacement toward the support foot; default the sway "
                    "of KHR-3's linear inverted pendulum for the period, at least 0.05 m "
                    "(0.05 m up to 0.8 s, 0.077 m at 1.5 s)"),
    "lift": KeySpec("m", 0.03, 0.0, 0.2, "swing ankle clearance at mid-swing"),
    "alpha": KeySpec("1/s", None, 0.0, 20.0,
                     "pelvis x speed at t1 and t2 is alpha*b and alpha*f; default 1/period"),
    "beta": KeySpec("1/s", None, 0.0, 20.0,
                    "pelvis x speed at t0 is beta*|f-b|; default 1/period"),
    "sway_velocity": KeySpec("m/s", None, 0.0, 2.0,
                             "alpha_1: pelvis y speed through the centre line at t1 and t2; "
                             "default: the speed that keeps the pendulum's ZMP on the support "
                             "ankle through the swing (lipm_sway_velocity), at least "
                             "4*sway/(period*(1+dsp_ratio)), at most sway/dsp_time and the "
                             "6*sway/swing that keeps each half sway monotone"),
}

#: Top-level numeric keys of a plan beyond docs/interfaces.md's fixed ones (added, never renamed).
PLAN_NUMBERS: dict[str, KeySpec] = {
    "rate": KeySpec("Hz", 100.0, 1.0, 100000.0, "samples per second of the trajectories"),
    "start_duration": KeySpec("s", None, 0.1, 10.0,
                              "standing to the first lift-off; default 1.5 first periods"),
    "stop_duration": KeySpec("s", None, 0.1, 10.0,
                             "last double support to standing still; default 1.5 last "
                             "periods"),
    "height": KeySpec("m", None, 0.2, 2.0,
                      "pelvis point height while walking; default the model's ankle height "
                      "plus 92.8 % of its leg reach (KHR-3: 0.640 m)"),
    "foot_spacing": KeySpec("m", None, 0.05, 0.6,
                            "nominal lateral distance between the ankle points; default the "
                            "model's hip spacing (KHR-3: 0.177 m)"),
}

PLAN_KEYS = ("name", "model", "rate", "first_swing", "defaults", "steps", "terrain",
             "crossing", "pelvis", *[k for k in PLAN_NUMBERS if k != "rate"])
STEP_ENTRY_KEYS = (*STEP_KEYS, "pelvis", "repeat")
MAX_REPEAT = 100000
MAX_STEPS = 200000
#: largest plan file read (bytes), and most bumps and pits in a plan's terrain (with --bump:
#: 200 pits of adversarial extents need 20,000 ground tiles, a second to compile)
MAX_PLAN_BYTES = 50_000_000
MAX_TERRAIN = 200


#: the linear inverted pendulum behind the default sway: KHR-3's centre of mass height (m)
#: and half its foot spacing (m)
LIPM_HEIGHT = 0.75
LIPM_HALF_SPACING = 0.0885
#: the least default sway (m): below 0.8 s the pendulum's own sway is too little for the
#: simulated KHR-3, whose compliant ankles make it rock
MIN_SWAY = 0.05


def lipm_sway(period: float) -> float:
    """The steady sway amplitude of a linear inverted pendulum whose ZMP alternates between
    the feet every ``period``::

        Sy = d (1 - 1 / cosh(w T / 2)),   w = sqrt(g / z_c)

    with ``d`` half the foot spacing and ``z_c`` the height of the centre of mass (KHR-3's:
    0.0885 m, 0.75 m): 0.027 m at 0.5 s, 0.049 m at 0.8 s, 0.077 m at 1.5 s. Slow steps need the
    weight carried over the foot, fast ones only rocked toward it."""
    w = math.sqrt(9.81 / LIPM_HEIGHT)
    return LIPM_HALF_SPACING * (1.0 - 1.0 / math.cosh(0.5 * w * period))


def lipm_sway_velocity(period: float, sway: float, dsp_ratio: float = 0.0) -> float:
    """alpha_1 for which the sway of eq. (4) keeps the ZMP of a linear inverted pendulum on
    the support ankle: each half of the sway is a cubic over ``h = (1 - r) T / 2`` from the
    centre line at ``alpha_1`` to ``Sy`` at rest, so its ZMP ``y - y''/w^2`` is
    ``(4 a h - 6 Sy)/k`` at lift-off and ``Sy + (6 Sy - 2 a h)/k`` at mid-swing
    (``k = w^2 h^2``, ``w = sqrt(g / z_c)``). Their mean on the ankle (``d`` from the centre
    line) gives::

        alpha_1 = k (2 d - Sy) / (2 h)

    (0.316 m/s for 50 mm at 0.8 s where ``4 Sy / T`` gives 0.238 m/s: the ZMP would sweep
    from 55 mm inside the ankle at lift-off to 73 mm outside it, at the sole's edge, at
    mid-swing, and the compliant ankles lag that sway)."""
    w2 = 9.81 / LIPM_HEIGHT
    h = 0.5 * period * (1.0 - dsp_ratio)
    return max(0.0, w2 * h * h * (2.0 * LIPM_HALF_SPACING - sway) / (2.0 * h))


def sway_warnings(plan: "Plan", low: float = 0.7, high: float = 1.5) -> list[str]:
    """Steps whose sway is far from the default for their period (outside ``low``..``high``
    times it): too little and slow steps cannot carry the weight over the foot, too much and
    fast ones throw it past. One line per run of such steps."""
    out: list[str] = []
    run: int | None = None
    for i, step in enumerate(plan.steps + (None,)):
        bad = False
        if step is not None:
            assert step.sway is not None  # a built Step's sway is set (Step.__post_init__)
            bad = not (low <= step.sway / _derived("sway", step.period, 0.0,
                                                   step.dsp_ratio) <= high)
        if bad and run is None:
            run = i
        if not bad and run is not None:
            s0 = plan.steps[run]
            assert s0.sway is not None  # derived in Step.__post_init__
            want = _derived("sway", s0.period, 0.0, s0.dsp_ratio)
            steps = f"step {run}" if i - 1 == run else f"steps {run}-{i - 1}"
            out.append(f"{steps}: sway {s0.sway * 1000:.0f} mm is far from the "
                       f"{want * 1000:.0f} mm a {s0.period:.2f} s step wants (the default); "
                       "the simulated robot may fall")
            run = None
    return out


def _derived(name: str, period: float, sway: float | None, dsp_ratio: float) -> float:
    """The default of a Step key left as None; ``sway`` (None while the sway itself is being
    derived) is only read for ``sway_velocity``."""
    if name == "sway":
        return max(MIN_SWAY, lipm_sway(period))
    if name in ("alpha", "beta"):
        return 1.0 / period
    if name == "sway_velocity":
        assert sway is not None  # Step.__post_init__ derives the sway before sway_velocity
        # at most 3 Sy/h, which keeps each half sway monotone (Fritsch-Carlson), and
        # Sy/dsp_time, which keeps a long double support's glide within one sway
        glide = sway / (period * dsp_ratio) if dsp_ratio > 0.0 else math.inf
        monotone = 6.0 * sway / (period * (1.0 - dsp_ratio))
        return max(4.0 * sway / (period * (1.0 + dsp_ratio)),
                   min(lipm_sway_velocity(period, sway, dsp_ratio), glide, monotone))
    raise KeyError(name)


def _as_float(value: int | float, key: str) -> float:
    """A plan number as a float, finite."""
    try:
        value = float(value)
    except OverflowError:
        raise PlanError("is too large a number", where=key) from None
    if not math.isfinite(value):
        raise PlanError(f"must be finite, got {value!r}", where=key)
    return value


@dataclass(frozen=True)
class Step:
    """One step of a plan, SI units (``turn`` in radians).

    ``alpha``, ``beta`` and ``sway_velocity`` left as ``None`` take their derived defaults
    (:data:`STEP_KEYS`). Construction validates every value; a bad one raises
    :class:`~hubowalk.errors.PlanError` naming the key.
    """

    period: float = 0.8
    dsp_ratio: float = 0.05
    stride: float = 0.0
    side: float = 0.0
    turn: float = 0.0
    sway: float | None = None
    lift: float = 0.03
    alpha: float | None = None
    beta: float | None = None
    sway_velocity: float | None = None
    pelvis: PelvisMode | None = None     # None: the plan's

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
                continue
            if f.name == "pelvis":
                if value not in PELVIS_MODES:
                    raise PlanError(f"must be 'paper' or 'balanced', got {value!r}",
                                    where="pelvis")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise PlanError(f"must be a number, got {value!r}", where=f.name)
            spec = STEP_KEYS[f.name]
            value = _as_float(value, f.name)
            shown = math.degrees(value) if spec.degrees else value
            problem = spec.check(shown)
            if problem:
                raise PlanError(problem, where=f.name)
            object.__setattr__(self, f.name, float(value))
        for name in ("sway", "alpha", "beta", "sway_velocity"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, _derived(name, self.period, self.sway,
                                                        self.dsp_ratio))
        if self.swing_time < 0.1:
            raise PlanError(f"the swing lasts {self.swing_time:.3f} s "
                            "(period*(1-dsp_ratio)); it must be at least 0.1 s",
                            where="dsp_ratio")

    @property
    def swing_time(self) -> float:
        """t2 - t1: the single-support part of the period, seconds."""
        return self.period * (1.0 - self.dsp_ratio)

    @property
    def dsp_time(self) -> float:
        """The double support after the swing, seconds."""
        return self.period * self.dsp_ratio


@dataclass(frozen=True)
class Plan:
    """A validated step plan (see docs/interfaces.md for the YAML form)."""

    steps: tuple[Step, ...]
    name: str | None = None
    model: str = "khr3"
    rate: float = 100.0
    first_swing: Side = "right"
    start_duration: float | None = None
    stop_duration: float | None = None
    height: float | None = None
    foot_spacing: float | None = None
    crossing: Literal["exact", "paper"] = "exact"
    pelvis: PelvisMode = "paper"
    terrain: tuple[Bump, ...] = ()
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "steps", tuple(self.steps))
        object.__setattr__(self, "terrain", tuple(self.terrain))
        if not self.steps:
            raise PlanError("a plan needs at least one step", self.source, where="steps")
        if self.first_swing not in ("left", "right"):
            raise PlanError(f"must be 'left' or 'right', got {self.first_swing!r}",
                            self.source, where="first_swing")
        if self.crossing not in ("exact", "paper"):
            raise PlanError(f"must be 'exact' or 'paper', got {self.crossing!r}",
                            self.source, where="crossing")
        if self.pelvis not in PELVIS_MODES:
            raise PlanError(f"must be 'paper' or 'balanced', got {self.pelvis!r}",
                            self.source, where="pelvis")
        for key, spec in PLAN_NUMBERS.items():
            value = getattr(self, key)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise PlanError(f"must be a finite number, got {value!r}", self.source,
                                where=key)
            try:
                value = _as_float(value, key)
            except PlanError as exc:
                raise PlanError(exc.reason, self.source, where=key) from None
            problem = spec.check(value)
            if problem:
                raise PlanError(problem, self.source, where=key)
            object.__setattr__(self, key, float(value))
        if self.start_duration is None:
            object.__setattr__(self, "start_duration", 1.5 * self.steps[0].period)
        if self.stop_duration is None:
            object.__setattr__(self, "stop_duration", 1.5 * self.steps[-1].period)

    @property
    def duration(self) -> float:
        """Start phase, every step's period, and the stop phase: seconds."""
        # both set in __post_init__ (from the first and last step's period when None)
        assert self.start_duration is not None and self.stop_duration is not None
        return self.start_duration + sum(s.period for s in self.steps) + self.stop_duration

    def with_rate(self, rate: float) -> "Plan":
        return replace(self, rate=rate)


# --------------------------------------------------------------------------- YAML loading

def _line(node: yaml.Node) -> int:
    return node.start_mark.line + 1


def _suggest(key: str, known: tuple[str, ...]) -> str:
    close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
    if close:
        return f"unknown key (did you mean '{close[0]}'?)"
    return f"unknown key (known keys: {', '.join(known)})"


#: flow collections (``[`` ``{``) nested deeper than this are refused as they are scanned: a
#: plan needs four levels, and PyYAML's scanner costs O(depth^2) (3000 ``[``: 0.7 s, 30000: 70)
MAX_FLOW_DEPTH = 100


class _NestedTooDeep(Exception):
    """A flow collection nested deeper than :data:`MAX_FLOW_DEPTH`, at ``line`` (from 1)."""

    def __init__(self, line: int) -> None:
        super().__init__(line)
        self.line = line


class _SafeLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing flow collections deeper than :data:`MAX_FLOW_DEPTH`."""

    def fetch_flow_collection_start(self, TokenClass: Any) -> None:
        if self.flow_level >= MAX_FLOW_DEPTH:
            raise _NestedTooDeep(self.line + 1)
        super().fetch_flow_collection_start(TokenClass)


class _Loader:
    """Walks a composed YAML node tree so that every error can name its line."""

    def __init__(self, text: str, path: str | None) -> None:
        self.path = path
        self._text = text
        try:
            self._yaml = _SafeLoader(text)
        except yaml.reader.ReaderError as exc:  # a character YAML forbids (NUL, controls)
            raise _reader_error(exc, text, path) from None

    def error(self, reason: str, node: yaml.Node | None, where: str | None) -> PlanError:
        return PlanError(reason, self.path, _line(node) if node is not None else None, where)

    def root(self) -> yaml.Node | None:
        try:
            return self._yaml.get_single_node()
        except _NestedTooDeep as exc:
            raise PlanError("invalid YAML: nested too deeply (a plan needs four levels)",
                            self.path, exc.line) from None
        except RecursionError:
            raise PlanError("invalid YAML: nested too deeply (a plan needs four levels)",
                            self.path) from None
        except yaml.reader.ReaderError as exc:
            raise _reader_error(exc, self._text, self.path) from None
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            line = mark.line + 1 if mark is not None else None
            problem = exc.problem or str(exc)
            raise PlanError(f"invalid YAML: {problem}", self.path, line) from None
        except yaml.YAMLError as exc:
            raise PlanError(f"invalid YAML: {exc}", self.path) from None
        finally:
            self._yaml.dispose()

    def mapping(self, node: yaml.Node, where: str | None) -> list[tuple[str, yaml.Node, yaml.Node]]:
        if not isinstance(node, yaml.MappingNode):
            raise self.error("must be a mapping of key: value", node, where)
        items = []
        seen: set[str] = set()
        for knode, vnode in node.value:
            key = self.scalar(knode, where)
            if not isinstance(key, str):
                raise self.error(f"keys must be names, got {key!r}", knode, where)
            if key in seen:
                raise self.error("key given twice", knode, f"{where}.{key}" if where else key)
            seen.add(key)
            items.append((key, knode, vnode))
        return items

    def scalar(self, node: yaml.Node, where: str | None) -> Any:
        if not isinstance(node, yaml.ScalarNode):
            raise self.error("must be a single value", node, where)
        try:
            return self._yaml.construct_object(node, deep=True)
        except yaml.YAMLError as exc:
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            raise self.error(f"invalid value: {problem}", node, where) from None
        except (ValueError, OverflowError) as exc:  # e.g. an int past Python's digit limit
            raise self.error(f"invalid value {_shorten(node.value)}: {exc}", node,
                             where) from None

    def number(self, node: yaml.Node, where: str) -> float:
        value = self.scalar(node, where)
        if isinstance(value, str) and node.style is None and _FLOAT_12.fullmatch(value):
            value = float(value)  # YAML 1.2 float that YAML 1.1 reads as text: 1e-1
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(f"must be a number, got {_shorten(value)}", node, where)
        try:
            value = float(value)
        except OverflowError:
            raise self.error(f"{_shorten(node.value)} is too large a number", node,
                             where) from None
        if not math.isfinite(value):
            raise self.error(f"must be finite, got {value!r}", node, where)
        return value


#: a YAML 1.2 (core schema) float; YAML 1.1, which PyYAML speaks, reads ``1e-1`` as text
_FLOAT_12 = re.compile(r"[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?")


def _shorten(value: Any, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def _reader_error(exc: "yaml.reader.ReaderError", text: str, path: str | None) -> PlanError:
    """A character YAML forbids (NUL, a control character): named, with its line."""
    pos = exc.position if isinstance(exc.position, int) else 0
    line = text[:pos].count("\n") + 1 if isinstance(text, str) else None
    char = exc.character
    code = ord(char) if isinstance(char, str) and len(char) == 1 else char
    shown = f"U+{code:04X}" if isinstance(code, int) else repr(char)
    return PlanError(f"invalid YAML: the character {shown} is not allowed in a YAML file",
                     path, line)


def _pelvis_mode(ld: _Loader, node: yaml.Node, where: str) -> str:
    value = ld.scalar(node, where)
    if value not in PELVIS_MODES:
        raise ld.error(f"must be 'paper' (eqs. 1-4 as printed) or 'balanced' (the free "
                       f"speeds chosen for the ZMP), got {value!r}", node, where)
    return value


def _step_values(ld: _Loader, node: yaml.Node, where: str, allow_repeat: bool
                 ) -> tuple[dict[str, tuple[Any, yaml.Node]], int]:
    values: dict[str, tuple[Any, yaml.Node]] = {}
    repeat = 1
    known = STEP_ENTRY_KEYS if allow_repeat else (*STEP_KEYS, "pelvis")
    for key, knode, vnode in ld.mapping(node, where):
        kwhere = f"{where}.{key}"
        if key not in known:
            if key == "repeat":
                raise ld.error("repeat belongs on a step, not in defaults", knode, kwhere)
            raise ld.error(_suggest(key, known), knode, kwhere)
        if key == "repeat":
            value = ld.scalar(vnode, kwhere)
            if isinstance(value, bool) or not isinstance(value, int) \
                    or not 1 <= value <= MAX_REPEAT:
                raise ld.error(f"must be a whole number from 1 to {MAX_REPEAT}, got {value!r}",
                               vnode, kwhere)
            repeat = value
            continue
        if key == "pelvis":
            values[key] = (_pelvis_mode(ld, vnode, kwhere), vnode)
            continue
        value = ld.number(vnode, kwhere)
        problem = STEP_KEYS[key].check(value)
        if problem:
            raise ld.error(problem, vnode, kwhere)
        values[key] = (value, vnode)
    return values, repeat


def _make_step(ld: _Loader, values: dict[str, tuple[Any, yaml.Node]], node: yaml.Node,
               where: str) -> Step:
    kwargs: dict[str, Any] = {}
    for key, (value, _) in values.items():
        kwargs[key] = math.radians(value) if key in STEP_KEYS and STEP_KEYS[key].degrees \
            else value
    try:
        return Step(**kwargs)
    except PlanError as exc:
        vnode = values.get(exc.where or "", (None, node))[1] if exc.where else node
        raise ld.error(exc.reason, vnode, f"{where}.{exc.where}" if exc.where else where) \
            from None


def parse_plan(text: str, path: str | None = None) -> Plan:
    """Parse and validate a YAML step plan given as text.

    Raises:
        PlanError: naming ``path``, the line and the key of the first problem.
    """
    ld = _Loader(text, path)
    root = ld.root()
    if root is None:
        raise PlanError("the plan is empty (it needs at least a steps: list)", path)
    top: dict[str, tuple[yaml.Node, yaml.Node]] = {}
    for key, knode, vnode in ld.mapping(root, None):
        if key not in PLAN_KEYS:
            raise ld.error(_suggest(key, PLAN_KEYS), knode, key)
        top[key] = (knode, vnode)
    if "steps" not in top:
        raise PlanError("the plan has no steps: list", path, _line(root), "steps")

    kwargs: dict[str, Any] = {"source": path}
    for key in ("name", "model"):
        if key in top:
            value = ld.scalar(top[key][1], key)
            if not isinstance(value, str) or not value.strip():
                raise ld.error(f"must be a text, got {value!r}", top[key][1], key)
            kwargs[key] = value
    if "first_swing" in top:
        value = ld.scalar(top["first_swing"][1], "first_swing")
        if value not in ("left", "right"):
            raise ld.error(f"must be 'left' or 'right', got {value!r}", top["first_swing"][1],
                           "first_swing")
        kwargs["first_swing"] = value
    if "crossing" in top:
        value = ld.scalar(top["crossing"][1], "crossing")
        if value not in ("exact", "paper"):
            raise ld.error(f"must be 'exact' (solve eq. 1 for t0) or 'paper' (eq. 3), "
                           f"got {value!r}", top["crossing"][1], "crossing")
        kwargs["crossing"] = value
    if "pelvis" in top:
        kwargs["pelvis"] = _pelvis_mode(ld, top["pelvis"][1], "pelvis")
    for key, spec in PLAN_NUMBERS.items():
        if key in top:
            value = ld.number(top[key][1], key)
            problem = spec.check(value)
            if problem:
                raise ld.error(problem, top[key][1], key)
            kwargs[key] = value

    defaults: dict[str, tuple[Any, yaml.Node]] = {}
    if "defaults" in top:
        defaults, _ = _step_values(ld, top["defaults"][1], "defaults", allow_repeat=False)

    snode = top["steps"][1]
    if not isinstance(snode, yaml.SequenceNode):
        raise ld.error("must be a list of steps", snode, "steps")
    if not snode.value:
        raise ld.error("a plan needs at least one step", snode, "steps")
    steps: list[Step] = []
    for i, entry in enumerate(snode.value):
        where = f"steps[{i}]"
        values, repeat = _step_values(ld, entry, where, allow_repeat=True)
        step = _make_step(ld, {**defaults, **values}, entry, where)
        if len(steps) + repeat > MAX_STEPS:
            raise ld.error(f"the plan would have more than {MAX_STEPS} steps", entry, where)
        steps.extend([step] * repeat)
    kwargs["steps"] = tuple(steps)

    if "terrain" in top:
        tnode = top["terrain"][1]
        if not isinstance(tnode, yaml.SequenceNode):
            raise ld.error("must be a list of bumps", tnode, "terrain")
        bumps = []
        if len(tnode.value) > MAX_TERRAIN:
            raise ld.error(f"{len(tnode.value)} bumps and pits; at most {MAX_TERRAIN}", tnode,
                           "terrain")
        for i, entry in enumerate(tnode.value):
            where = f"terrain[{i}]"
            bump: dict[str, float | None] = {}
            for key, knode, vnode in ld.mapping(entry, where):
                bump[key] = (ld.number(vnode, f"{where}.{key}")
                             if key in ("x", "y", "length", "width", "height") else None)
                if bump[key] is None:
                    raise ld.error(_suggest(key, ("x", "y", "length", "width", "height")),
                                   knode, f"{where}.{key}")
            try:
                bumps.append(Bump.from_mapping(bump))
            except BumpError as exc:
                raise ld.error(exc.reason, entry, f"{where}.{exc.key}" if exc.key else where) \
                    from None
        kwargs["terrain"] = tuple(bumps)
    try:
        return Plan(**kwargs)
    except PlanError as exc:
        node = top.get(exc.where or "", (None, None))[1]
        raise PlanError(exc.reason, path, _line(node) if node is not None else None,
                        exc.where) from None


def load_plan(path: str | os.PathLike) -> Plan:
    """Read and validate a YAML step plan file.

    Raises:
        PlanError: the file is missing or unreadable, or the plan is invalid.
    """
    path = os.fspath(path)
    try:
        info = os.stat(path)
        if stat.S_ISDIR(info.st_mode):
            raise IsADirectoryError(path)
        if not stat.S_ISREG(info.st_mode):   # /dev/zero, a pipe: it may never end
            raise PlanError("not a regular file (a plan is a YAML file)", path)
        if info.st_size > MAX_PLAN_BYTES:
            raise PlanError(f"{info.st_size / 1e6:.0f} MB is too large for a plan (at most "
                            f"{MAX_PLAN_BYTES / 1e6:.0f} MB: {MAX_STEPS} steps need far "
                            "less)", path)
        with open(path, encoding="utf-8") as fh:
            text = fh.read(MAX_PLAN_BYTES + 1)
    except FileNotFoundError:
        raise PlanError("no such file", path) from None
    except IsADirectoryError:
        raise PlanError("is a directory, not a plan file", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise PlanError(f"cannot read: {exc}", path) from None
    return parse_plan(text, path)
