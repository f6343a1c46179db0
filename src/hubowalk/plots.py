"""The paper's figures, redrawn from hubowalk's own output (matplotlib, an optional extra).

Kinds (``hubowalk plot --kind``):

- ``profile`` (Fig. 5 / Fig. 6): ankle and pelvis x against time, t1, t0 and t2 marked;
- ``marking`` (Fig. 16): pelvis sway (y) and the step period against time;
- ``forward`` (Fig. 17): step length against time, and the ankle trajectories (x and z);
- ``zmp`` (runs): planned against measured ZMP, inside the soles that carried the robot;
- ``ft`` (runs): ankle F/T forces and moments, with the controllers' activity and the
  landing holds marked;
- ``joints``: the leg joints, planned (and, for runs, commanded) against measured.

The input is a plan (.yaml: generated in memory) or an MCAP file written by ``hubowalk plan``
or ``hubowalk simulate``; everything is read back from its topics, as a user's script would.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import HubowalkError
from .model import LEG_JOINTS
from .sensing import CONTACT_FORCE

KINDS = ("profile", "marking", "forward", "zmp", "ft", "joints")
RUN_KINDS = ("zmp", "ft")
FORMATS = (".png", ".svg", ".pdf")


class PlotError(HubowalkError):
    """A plot cannot be made from this input (a missing topic, a kind for runs only...)."""


@dataclass
class Walk:
    """The tables a figure needs: topic -> {column: array}, and what the input was."""

    tables: dict[str, dict[str, np.ndarray]]
    steps: list[dict]
    events: list[dict]
    is_run: bool
    title: str
    model: str | None

    def table(self, topic: str) -> dict[str, np.ndarray]:
        if topic not in self.tables:
            raise PlotError(f"the input has no {topic} topic")
        return self.tables[topic]


#: topics no figure draws: not decoded (the transforms are a third of a run's reading time)
_UNDRAWN = ("/tf", "/scene", "/terrain", "/robot_description")


def _from_mcap(path: str) -> Walk:
    from .mcaplog import LogError, list_topics, read_metadata, read_topics
    from .tables import table

    try:
        topics: list[str] | None = [t for t in list_topics(path) if t not in _UNDRAWN]
    except LogError:              # no summary (a run cut short): every topic, as it comes
        topics = None
    data = read_topics(path, topics)
    tables = {}
    for topic, td in data.items():
        if topic in ("/plan/steps", "/sim/events") + _UNDRAWN:
            continue
        tab = table(td)
        cols = tab.numeric()
        cols["time"] = tab.time
        tables[topic] = cols
    meta = read_metadata(path).get("hubowalk", {})
    steps = data["/plan/steps"].messages if "/plan/steps" in data else []
    events = [dict(m, t=t) for t, m in zip(data["/sim/events"].t, data["/sim/events"].messages)] \
        if "/sim/events" in data else []
    # the file names its model (khr3, or the model file's name: no path of the machine that
    # wrote it); a model file is looked for as given, then beside the log
    model = meta.get("model") or None
    if model and model != "khr3":
        from .model import ModelError, resolve_model

        try:
            model = resolve_model(model, os.path.dirname(os.path.abspath(path)))
        except ModelError:
            pass                      # said when a figure needs it
    return Walk(tables, steps, events, "/sim/pelvis" in data,
                meta.get("name") or os.path.basename(path), model)


def _from_plan(path: str) -> Walk:
    from .gait import LEFT, PELVIS, RIGHT, generate
    from .joints import gait_config, plan_joints
    from .model import RobotModel
    from .plan import load_plan
    from .planlog import step_message
    from .zmp import plan_zmp

    plan = load_plan(path)
    model = RobotModel.load(plan.model, os.path.dirname(os.path.abspath(path)))
    traj = generate(plan, config=gait_config(plan, model))
    joints = plan_joints(model, traj)
    zmp = plan_zmp(model, traj, joints)
    tables = {}
    for topic, base in (("/plan/pelvis", PELVIS), ("/plan/ankle/left", LEFT),
                        ("/plan/ankle/right", RIGHT)):
        tables[topic] = {"time": traj.t, **{k: traj.pos[:, base + i]
                                            for i, k in enumerate(("x", "y", "z", "yaw"))}}
    tables["/plan/joints"] = {"time": traj.t, **{n: joints.q[:, i]
                                                 for i, n in enumerate(joints.names)}}
    tables["/plan/zmp"] = {"time": traj.t, "x": zmp[:, 0], "y": zmp[:, 1]}
    return Walk(tables, [step_message(r) for r in traj.steps], [], False,
                plan.name or os.path.basename(path), model.path)


def load_walk(path: str) -> Walk:
    """Read a plan or an MCAP file into the tables the figures use."""
    from .mcaplog import is_mcap

    return _from_mcap(path) if is_mcap(path) else _from_plan(path)


def title(name: str, what: str, ref: str = "") -> str:
    """``name: what (ref)``, without repeating what the name already says (a plan named
    "forward walk (Fig. 17)" gets no second "(Fig. 17)")."""
    if ref and ref in name:
        ref = ""
    if what and what.lower() in name.lower():
        what = ""
    text = ", ".join(x for x in (what, f"({ref})" if ref else "") if x).replace(", (", " (")
    return f"{name}: {text}" if text else name


#: up to this many steps, t1, t0 and t2 are lines across the plot; beyond, ticks at its foot
LINE_STEPS = 8


def _mark_steps(ax, steps, with_t0: bool = True) -> None:
    if len(steps) <= LINE_STEPS:
        for s in steps:
            ax.axvline(s["t1"], color="0.6", lw=0.6, ls="--")
            ax.axvline(s["t2"], color="0.3", lw=0.6, ls="-")
            if with_t0 and s.get("t0") is not None:
                ax.axvline(s["t0"], color="tab:red", lw=0.6, ls=":")
        return
    # a long walk: short ticks along the bottom, not a forest of lines over the curves
    tr = ax.get_xaxis_transform()
    for key, color, y in (("t1", "0.6", 0.0), ("t2", "0.3", 0.03), ("t0", "tab:red", 0.015)):
        ts = [s[key] for s in steps if s.get(key) is not None]
        if ts and (with_t0 or key != "t0"):
            ax.vlines(ts, y, y + 0.03, transform=tr, color=color, lw=0.8)


def _profile(fig, walk: Walk) -> None:
    ax = fig.add_subplot(1, 1, 1)
    for topic, label, style in (("/plan/ankle/left", "left ankle x", "-"),
                                ("/plan/ankle/right", "right ankle x", "-"),
                                ("/plan/pelvis", "pelvis x", "--")):
        tab = walk.table(topic)
        ax.plot(tab["time"], tab["x"], style, label=label)
    if walk.is_run:
        for topic, label in (("/sim/ankle/left", "left ankle x (measured)"),
                             ("/sim/ankle/right", "right ankle x (measured)"),
                             ("/sim/pelvis", "pelvis x (measured)")):
            tab = walk.table(topic)
            ax.plot(tab["time"], tab["x"], lw=0.8, alpha=0.6, label=label)
    _mark_steps(ax, walk.steps)
    ax.plot([], [], color="0.6", ls="--", lw=0.6, label="t1 (lift-off)")
    ax.plot([], [], color="tab:red", ls=":", lw=0.6, label="t0 (crossing)")
    ax.plot([], [], color="0.3", lw=0.6, label="t2 (landing)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("x (m)")
    ax.set_title(title(walk.title, "ankle and pelvis x", "Fig. 5 / Fig. 6"))
    ax.legend(loc="upper left", fontsize=8, ncol=2)
    ax.grid(alpha=0.3)


def step_changes(steps: list[dict]) -> list[tuple[str, float, str]]:
    """Where the period or the sway changes from one step to the next, lettered as the
    paper's Fig. 16 does: (letter, time of the step's lift-off, what changed)."""
    out: list[tuple[str, float, str]] = []
    for prev, s in zip(steps, steps[1:]):
        what = []
        if abs(s["period"] - prev["period"]) > 1e-9:
            what.append(f"T {prev['period'] * 1000:.0f}->{s['period'] * 1000:.0f} ms")
        if abs(s["sway"] - prev["sway"]) > 1e-9:
            what.append(f"Sy {prev['sway'] * 1000:.0f}->{s['sway'] * 1000:.0f} mm")
        if what:
            out.append((chr(ord("A") + len(out) % 26), float(s["t1"]), ", ".join(what)))
    return out


def _marking(fig, walk: Walk) -> None:
    ax1 = fig.add_subplot(3, 1, 1)
    pel = walk.table("/plan/pelvis")
    ax1.plot(pel["time"], pel["y"] * 1000, label="pelvis y (planned)")
    if walk.is_run:
        sim = walk.table("/sim/pelvis")
        ax1.plot(sim["time"], sim["y"] * 1000, lw=0.8, label="pelvis y (measured)")
    ax1.set_ylabel("sway y (mm)")
    ax1.set_title(title(walk.title, "marking time", "Fig. 16"))
    ax1.grid(alpha=0.3)
    if not walk.steps:
        raise PlotError("the marking figure needs the steps (/plan/steps)")
    t = [s["t1"] for s in walk.steps]
    ax2 = fig.add_subplot(3, 1, 2, sharex=ax1)
    ax2.step(t, [s["period"] * 1000 for s in walk.steps], where="post", color="tab:blue",
             label="step period T")
    ax2.set_ylabel("T (ms)")
    ax2.grid(alpha=0.3)
    ax3 = fig.add_subplot(3, 1, 3, sharex=ax1)
    ax3.step(t, [s["sway"] * 1000 for s in walk.steps], where="post", color="tab:orange",
             label="sway Sy")
    ax3.set_ylabel("Sy (mm)")
    ax3.set_xlabel("time (s)")
    ax3.grid(alpha=0.3)
    for ax in (ax2, ax3):
        lo, hi = ax.get_ylim()
        pad = max(0.15 * (hi - lo), 1.0)
        ax.set_ylim(lo - pad, hi + pad)
    changes = step_changes(walk.steps)
    for letter, tc, _ in changes:
        for ax in (ax1, ax2, ax3):
            ax.axvline(tc, color="tab:red", lw=0.8, ls="--")
        ax1.annotate(letter, (tc, 0.97), xycoords=ax1.get_xaxis_transform(), color="tab:red",
                     ha="left", va="top", fontsize=9, xytext=(2, 0), textcoords="offset points")
    ax1.legend(loc="lower right", fontsize=8)
    if changes:
        ax3.text(0.0, -0.55, "; ".join(f"{a}: {w}" for a, _, w in changes), fontsize=7,
                 transform=ax3.transAxes, va="top")


def _forward(fig, walk: Walk) -> None:
    if not walk.steps:
        raise PlotError("the forward figure needs the steps (/plan/steps)")
    ax1 = fig.add_subplot(3, 1, 1)
    ax1.step([s["t1"] for s in walk.steps], [s["f"] * 1000 for s in walk.steps],
             where="post", label="step length f")
    ax1.set_ylabel("step length (mm)")
    ax1.grid(alpha=0.3)
    lo, hi = ax1.get_ylim()
    ax1.set_ylim(lo, hi + 0.25 * (hi - lo))          # headroom for the "A" labels
    ax2 = fig.add_subplot(3, 1, 2, sharex=ax1)
    for side in ("left", "right"):
        tab = walk.table(f"/plan/ankle/{side}")
        ax2.plot(tab["time"], tab["x"], label=f"{side} ankle x")
    ax2.set_ylabel("ankle x (m)")
    ax2.legend(loc="upper left", fontsize=8)
    ax2.grid(alpha=0.3)
    ax3 = fig.add_subplot(3, 1, 3, sharex=ax1)
    for side, color in (("left", "tab:green"), ("right", "tab:red")):
        tab = walk.table(f"/plan/ankle/{side}")
        ax3.plot(tab["time"], (tab["z"] - tab["z"][0]) * 1000, color=color, lw=0.8,
                 label=f"{side} ankle lift (planned)")
    if walk.is_run:
        for side, color in (("left", "tab:green"), ("right", "tab:red")):
            tab = walk.table(f"/sim/ankle/{side}")
            ax3.plot(tab["time"], (tab["z"] - tab["z"][0]) * 1000, color=color, lw=0.6,
                     ls=":", label=f"{side} ankle (measured)")
    ax3.set_ylabel("ankle z (mm)")
    ax3.set_xlabel("time (s)")
    lo, hi = ax3.get_ylim()
    ax3.set_ylim(lo, hi + 0.7 * (hi - lo))          # the legend above the curves
    ax3.legend(loc="upper left", fontsize=7, ncol=4)
    ax3.grid(alpha=0.3)
    holds = [e["t"] for e in walk.events if e.get("kind") == "landing_hold_start"]
    for th in holds:
        for ax in (ax1, ax2, ax3):
            ax.axvline(th, color="tab:red", lw=0.8)
        ax1.annotate("A", (th, 0.95), xycoords=ax1.get_xaxis_transform(), color="tab:red",
                     ha="left", va="top", xytext=(2, 0), textcoords="offset points")
    ax1.set_title(title(walk.title, "step length and ankles"
                        + (", landing holds A" if holds else ""), "Fig. 17"))


def _footprints(walk: Walk) -> list[np.ndarray]:
    from .model import RobotModel

    model = RobotModel.load(walk.model)
    polys = []
    if walk.is_run:
        for side in ("left", "right"):
            ank, ft = walk.table(f"/sim/ankle/{side}"), walk.table(f"/sim/ft/{side}")
            loaded = ft["force.z"] > CONTACT_FORCE
            edges = np.flatnonzero(np.diff(loaded.astype(int)) == 1) + 1
            for k in edges:
                yaw = np.interp(ank["time"][k], walk.table(f"/plan/ankle/{side}")["time"],
                                walk.table(f"/plan/ankle/{side}")["yaw"])
                polys.append(_sole(model, side, ank["x"][k], ank["y"][k], yaw))
    else:
        for s in walk.steps:
            side = s["swing"]
            polys.append(_sole(model, side, s["landing"]["x"], s["landing"]["y"],
                               s["landing"]["yaw"]))
    return polys


def _sole(model, side, x, y, yaw) -> np.ndarray:
    from .zmp import _hull

    c, s = math.cos(yaw), math.sin(yaw)
    pts = model.sole_polygon(side) @ np.array([[c, s], [-s, c]]) + (x, y)
    return _hull(pts)


def _planned_zmp(walk: Walk) -> tuple[np.ndarray, np.ndarray]:
    """The planned ZMP: /plan/zmp when the file has it, else from the references it holds
    (joints by the kinematics, ZMP by Pinocchio over the sampled motion)."""
    if "/plan/zmp" in walk.tables:
        planned = walk.tables["/plan/zmp"]
        return planned["time"], np.column_stack([planned["x"], planned["y"]])
    from .joints import solve_joints
    from .model import RobotModel
    from .zmp import PinocchioModel, zmp_from_configurations

    model = RobotModel.load(walk.model)
    t = walk.table("/plan/pelvis")["time"]
    pos = np.column_stack([walk.table(topic)[k] for topic in
                           ("/plan/pelvis", "/plan/ankle/left", "/plan/ankle/right")
                           for k in ("x", "y", "z", "yaw")])
    pm = PinocchioModel(model)
    q = pm.q(solve_joints(model, t, pos, strict=False).qpos())
    dt = float(np.median(np.diff(t)))
    z = np.full((len(t), 2), np.nan)
    z[1:-1] = zmp_from_configurations(pm, q[:-2], q[1:-1], q[2:], dt)
    return t, z


def _zmp(fig, walk: Walk) -> None:
    from matplotlib.patches import Polygon

    if not walk.is_run:
        raise PlotError("the zmp figure is for a simulation run (hubowalk simulate)")
    ax = fig.add_subplot(1, 1, 1)
    for i, poly in enumerate(_footprints(walk)):
        ax.add_patch(Polygon(poly, closed=True, fill=True, alpha=0.15, color="tab:blue",
                             label="soles when they landed" if i == 0 else None))
    t_plan, zp = _planned_zmp(walk)
    # where a controller moved the references (a hold, a foot found lower) their second
    # differences are no acceleration: leave out what is far from the pelvis
    pel = walk.table("/plan/pelvis")
    far = np.hypot(zp[:, 0] - np.interp(t_plan, pel["time"], pel["x"]),
                   zp[:, 1] - np.interp(t_plan, pel["time"], pel["y"])) > 0.4
    zp = np.where(far[:, None], np.nan, zp)
    ax.plot(zp[:, 0], zp[:, 1], lw=1, label="planned ZMP (references)")
    zm = walk.table("/sim/zmp")
    ax.plot(zm["x"], zm["y"], lw=0.8, alpha=0.8, label="measured ZMP (ankle F/T)")
    xs = np.concatenate([zm["x"][np.isfinite(zm["x"])], pel["x"]])
    ys = np.concatenate([zm["y"][np.isfinite(zm["y"])], pel["y"]])
    ax.set_xlim(xs.min() - 0.2, xs.max() + 0.2)
    ax.set_ylim(ys.min() - 0.2, ys.max() + 0.2)
    # equal scales by the box, so that the limits above hold (adjustable="datalim" with
    # fixed limits is ignored, with a warning)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title(walk.title, "ZMP, planned and measured"))
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)


def _ft(fig, walk: Walk) -> None:
    if not walk.is_run:
        raise PlotError("the ft figure is for a simulation run (hubowalk simulate)")
    ctrl = walk.table("/sim/controllers")
    axes: list[Any] = []                # matplotlib Axes
    for i, side in enumerate(("left", "right")):
        ft = walk.table(f"/sim/ft/{side}")
        ax = fig.add_subplot(3, 1, i + 1, sharex=axes[0] if axes else None)
        ax.plot(ft["time"], ft["force.z"], label="force z (N)")
        ax.set_ylabel(f"{side} Fz (N)")
        # a landing spike lasts a few ticks: scale to the walk, and say when it is cut
        ax.set_ylim(*robust_limits(ft["force.z"], include=0.0))
        axm = ax.twinx()
        axm.plot(ft["time"], ft["torque.x"], lw=0.7, color="tab:orange", label="Mx (N m)")
        axm.plot(ft["time"], ft["torque.y"], lw=0.7, color="tab:green", label="My (N m)")
        axm.set_ylim(*robust_limits(np.concatenate([ft["torque.x"], ft["torque.y"]])))
        axm.set_ylabel("moment (N m)")
        peak = float(np.nanmax(ft["force.z"])) if len(ft["force.z"]) else 0.0
        if peak > ax.get_ylim()[1]:
            ax.text(0.01, 0.95, f"peaks up to {peak:.0f} N cut", transform=ax.transAxes,
                    fontsize=7, va="top")
        hold = ctrl["landing_hold"] > 0.5
        ax.fill_between(ft["time"], 0, 1, where=hold, color="tab:red", alpha=0.3,
                        transform=ax.get_xaxis_transform(), label="landing hold")
        a, b = ax.get_legend_handles_labels()
        c, d = axm.get_legend_handles_labels()
        ax.legend(a + c, b + d, loc="upper right", fontsize=7, ncol=4)
        ax.grid(alpha=0.3)
        axes.append(ax)
    ax = fig.add_subplot(3, 1, 3, sharex=axes[0])
    for key, label in (("damping.left.roll", "damping left roll"),
                       ("damping.left.pitch", "damping left pitch"),
                       ("damping.right.roll", "damping right roll"),
                       ("damping.right.pitch", "damping right pitch"),
                       ("landing.left.roll", "landing orientation left roll"),
                       ("landing.right.roll", "landing orientation right roll")):
        ax.plot(ctrl["time"], np.degrees(ctrl[key]), lw=0.7, label=label)
    ax.fill_between(ctrl["time"], 0, 1, where=ctrl["zmp_active"] > 0.5, color="tab:purple",
                    alpha=0.2, transform=ax.get_xaxis_transform(), label="ZMP control")
    ax.set_ylabel("ankle offsets (deg)")
    ax.set_xlabel("time (s)")
    ax.legend(loc="upper right", fontsize=7, ncol=3)
    ax.grid(alpha=0.3)
    axes[0].set_title(title(walk.title, "ankle F/T and the controllers"))


def robust_limits(values: np.ndarray, include: float | None = None,
                  q: float = 0.5) -> tuple[float, float]:
    """Axis limits from the q-th and (100-q)-th percentiles with 15 % headroom, so that a
    few ticks of impact do not squash the rest."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if not v.size:
        return (-1.0, 1.0)
    lo, hi = np.percentile(v, [q, 100 - q])
    if include is not None:
        lo, hi = min(lo, include), max(hi, include)
    pad = 0.15 * (hi - lo) if hi > lo else 1.0
    return float(lo - pad), float(hi + pad)


def _joints(fig, walk: Walk) -> None:
    names = LEG_JOINTS["right"] + LEG_JOINTS["left"]
    plan = walk.tables.get("/plan/joints")
    cmd = walk.tables.get("/sim/command")
    meas = walk.tables.get("/sim/joints")
    if plan is None and cmd is None:
        raise PlotError("the input has no joint trajectories (/plan/joints or /sim/command)")
    for i, name in enumerate(names):
        ax = fig.add_subplot(4, 3, i + 1)
        if plan is not None and name in plan:
            ax.plot(plan["time"], np.degrees(plan[name]), lw=1, label="planned")
        if cmd is not None and name in cmd:
            ax.plot(cmd["time"], np.degrees(cmd[name]), lw=0.8, label="commanded")
        if meas is not None and f"position.{name}" in meas:
            ax.plot(meas["time"], np.degrees(meas[f"position.{name}"]), lw=0.8, alpha=0.8,
                    label="measured")
        ax.set_title(name, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        if i == 0:
            ax.legend(fontsize=7)
        if i % 3 == 0:
            ax.set_ylabel("deg", fontsize=8)
        if i >= 9:
            ax.set_xlabel("time (s)", fontsize=8)
    fig.suptitle(title(walk.title, "leg joints"))


_DRAW = {"profile": _profile, "marking": _marking, "forward": _forward, "zmp": _zmp,
         "ft": _ft, "joints": _joints}


def figure(walk: Walk, kind: str, width: float = 10.0, height: float = 6.0, dpi: int = 100):
    """The matplotlib Figure of ``kind`` (the caller closes it)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    if kind not in _DRAW:
        raise PlotError(f"unknown kind {kind!r} (kinds: {', '.join(KINDS)})")
    fig = Figure(figsize=(width, height), dpi=dpi)
    _DRAW[kind](fig, walk)
    fig.tight_layout()
    return fig


def plot(walk: Walk, kind: str, path: str, width: float = 10.0, height: float = 6.0,
         dpi: int = 100) -> None:
    """Draw ``kind`` of ``walk`` into ``path`` (.png, .svg or .pdf)."""
    fig = figure(walk, kind, width, height, dpi)
    fig.savefig(path, dpi=dpi)
