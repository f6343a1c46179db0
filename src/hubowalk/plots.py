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

import numpy as np

from .errors import HubowalkError
from .model import LEG_JOINTS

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


def _from_mcap(path: str) -> Walk:
    from .mcaplog import read_metadata, read_topics
    from .tables import table

    data = read_topics(path)
    tables = {}
    for topic, td in data.items():
        if topic in ("/plan/steps", "/sim/events", "/tf", "/scene", "/terrain",
                     "/robot_description"):
            continue
        tab = table(td)
        cols = tab.numeric()
        cols["time"] = tab.time
        tables[topic] = cols
    meta = read_metadata(path).get("hubowalk", {})
    steps = data["/plan/steps"].messages if "/plan/steps" in data else []
    events = [dict(m, t=t) for t, m in zip(data["/sim/events"].t, data["/sim/events"].messages)] \
        if "/sim/events" in data else []
    return Walk(tables, steps, events, "/sim/pelvis" in data,
                meta.get("name") or os.path.basename(path), meta.get("model"))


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


def _mark_steps(ax, steps, with_t0: bool = True) -> None:
    for s in steps:
        ax.axvline(s["t1"], color="0.6", lw=0.6, ls="--")
        ax.axvline(s["t2"], color="0.3", lw=0.6, ls="-")
        if with_t0 and s.get("t0") is not None:
            ax.axvline(s["t0"], color="tab:red", lw=0.6, ls=":")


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
    ax.set_title(f"{walk.title}: ankle and pelvis x (Fig. 5 / Fig. 6)")
    ax.legend(loc="upper left", fontsize=8, ncol=2)
    ax.grid(alpha=0.3)


def _marking(fig, walk: Walk) -> None:
    ax1 = fig.add_subplot(2, 1, 1)
    pel = walk.table("/plan/pelvis")
    ax1.plot(pel["time"], pel["y"] * 1000, label="pelvis y (planned)")
    if walk.is_run:
        sim = walk.table("/sim/pelvis")
        ax1.plot(sim["time"], sim["y"] * 1000, lw=0.8, label="pelvis y (measured)")
    ax1.set_ylabel("pelvis sway y (mm)")
    ax1.set_title(f"{walk.title}: marking time (Fig. 16)")
    ax1.legend(loc="upper right", fontsize=8)
    ax1.grid(alpha=0.3)
    ax2 = fig.add_subplot(2, 1, 2, sharex=ax1)
    if walk.steps:
        t = [s["t1"] for s in walk.steps]
        ax2.step(t, [s["period"] * 1000 for s in walk.steps], where="post", label="period")
        ax2b = ax2.twinx()
        ax2b.step(t, [s["sway"] * 1000 for s in walk.steps], where="post", color="tab:orange",
                  label="Sy")
        ax2b.set_ylabel("Sy (mm)", color="tab:orange")
    ax2.set_ylabel("step period (ms)")
    ax2.set_xlabel("time (s)")
    ax2.grid(alpha=0.3)


def _forward(fig, walk: Walk) -> None:
    ax1 = fig.add_subplot(2, 1, 1)
    if walk.steps:
        ax1.step([s["t1"] for s in walk.steps], [s["f"] * 1000 for s in walk.steps],
                 where="post", label="step length f")
    ax1.set_ylabel("step length (mm)")
    ax1.set_title(f"{walk.title}: forward walk (Fig. 17)")
    ax1.grid(alpha=0.3)
    ax2 = fig.add_subplot(2, 1, 2, sharex=ax1)
    for side in ("left", "right"):
        tab = walk.table(f"/plan/ankle/{side}")
        ax2.plot(tab["time"], tab["x"], label=f"{side} ankle x")
    ax2.set_ylabel("ankle x (m)")
    ax2.set_xlabel("time (s)")
    ax3 = ax2.twinx()
    for side, color in (("left", "tab:green"), ("right", "tab:red")):
        tab = walk.table(f"/plan/ankle/{side}")
        ax3.plot(tab["time"], (tab["z"] - tab["z"][0]) * 1000, color=color, lw=0.7,
                 alpha=0.7, label=f"{side} ankle lift")
    ax3.set_ylabel("ankle lift (mm)")
    for e in walk.events:
        if e.get("kind") == "landing_hold_start":
            ax1.axvline(e["t"], color="tab:red", lw=1)
            ax1.annotate("A", (e["t"], ax1.get_ylim()[1]), color="tab:red")
    lines = ax2.get_legend_handles_labels()
    more = ax3.get_legend_handles_labels()
    ax2.legend(lines[0] + more[0], lines[1] + more[1], loc="upper left", fontsize=8)
    ax2.grid(alpha=0.3)


def _footprints(walk: Walk) -> list[np.ndarray]:
    from .model import RobotModel

    model = RobotModel.load(walk.model)
    polys = []
    if walk.is_run:
        for side in ("left", "right"):
            ank, ft = walk.table(f"/sim/ankle/{side}"), walk.table(f"/sim/ft/{side}")
            loaded = ft["force.z"] > 60.0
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
        z = walk.tables["/plan/zmp"]
        return z["time"], np.column_stack([z["x"], z["y"]])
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
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{walk.title}: ZMP, planned and measured")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)


def _ft(fig, walk: Walk) -> None:
    if not walk.is_run:
        raise PlotError("the ft figure is for a simulation run (hubowalk simulate)")
    ctrl = walk.table("/sim/controllers")
    axes = []
    for i, side in enumerate(("left", "right")):
        ft = walk.table(f"/sim/ft/{side}")
        ax = fig.add_subplot(3, 1, i + 1, sharex=axes[0] if axes else None)
        ax.plot(ft["time"], ft["force.z"], label="force z (N)")
        ax.set_ylabel(f"{side} Fz (N)")
        axm = ax.twinx()
        axm.plot(ft["time"], ft["torque.x"], lw=0.7, color="tab:orange", label="Mx (N m)")
        axm.plot(ft["time"], ft["torque.y"], lw=0.7, color="tab:green", label="My (N m)")
        axm.set_ylabel("moment (N m)")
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
    axes[0].set_title(f"{walk.title}: ankle F/T and the controllers")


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
    fig.suptitle(f"{walk.title}: leg joints")


_DRAW = {"profile": _profile, "marking": _marking, "forward": _forward, "zmp": _zmp,
         "ft": _ft, "joints": _joints}


def plot(walk: Walk, kind: str, path: str, width: float = 10.0, height: float = 6.0,
         dpi: int = 100) -> None:
    """Draw ``kind`` of ``walk`` into ``path`` (.png, .svg or .pdf)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if kind not in _DRAW:
        raise PlotError(f"unknown kind {kind!r} (kinds: {', '.join(KINDS)})")
    fig = plt.figure(figsize=(width, height), dpi=dpi)
    try:
        _DRAW[kind](fig, walk)
        fig.tight_layout()
        fig.savefig(path, dpi=dpi)
    finally:
        plt.close(fig)
