"""Closed-loop walking in MuJoCo: the online generator, the leg kinematics, the paper's
controllers and the position servos, over terrain, tick by tick.

Every control period (10 ms by default, the HUBO walking control period) the simulator

1. reads the ankle F/T sensors, the torso IMU and the joint states, and computes the measured
   ZMP from both feet;
2. runs the time scheduler (landing timing: at the end of a swing without contact the
   schedule holds and the foot keeps reaching down) and samples the online generator at the
   schedule time;
3. applies the Cartesian controllers (ZMP: pelvis; landing timing: swing ankle height), solves
   the leg kinematics, adds the ankle controllers (damping, landing orientation), and sends
   the joint position commands to the servos;
4. steps the physics (1 ms by default) to the next control period, and logs.

A simulation is a deterministic function of its plan, terrain, seed and options.
"""

from __future__ import annotations

import math
import time as wallclock
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .controllers import (CONTROLLERS, Damping, DampingGains, LandingGains,
                          LandingOrientation, LandingTiming, TimingGains, ZmpControl, ZmpGains)
from .errors import HubowalkError
from .gait import LEFT, PELVIS, RIGHT, WalkGenerator
from .joints import gait_config, solve_joints
from .kinematics import leg_ik_tick
from .model import LEG_JOINTS, RobotModel, builtin_path, builtin_scene
from .plan import Plan
from .simscene import build_scene, random_course
from .terrain import Bump

SIDES = ("left", "right")
#: a landed foot's height is taken as the ground's only beyond this (m): below it, servo lag
#: and the ankle's compliance, not terrain
GROUND_DEADBAND = 0.008
#: a foot that stood off the plan's ground returns to it over this fraction of its next swing
OFFSET_BLEND = 0.4
_BASE = {"left": LEFT, "right": RIGHT}


class SimulationError(HubowalkError):
    """Bad simulation options (an unknown controller, a control period that is not a whole
    number of physics steps, ...)."""


@dataclass(frozen=True)
class SimOptions:
    """How to simulate. Times in seconds, angles in radians."""

    control_period: float = 0.01
    physics_step: float = 0.001
    disable: frozenset[str] = frozenset()
    bumps: tuple[Bump, ...] = ()
    seed: int | None = None
    roughness: float = 0.005
    fall_tilt: float = math.radians(40.0)
    fall_height: float = 0.6          # of the planned pelvis height
    settle: float = 1.0               # standing after the plan ends (the ZMP controller's time)
    damping_gains: DampingGains = field(default_factory=DampingGains)
    landing_gains: LandingGains = field(default_factory=LandingGains)
    timing_gains: TimingGains = field(default_factory=TimingGains)
    zmp_gains: ZmpGains = field(default_factory=ZmpGains)

    def __post_init__(self) -> None:
        unknown = sorted(set(self.disable) - set(CONTROLLERS))
        if unknown:
            raise SimulationError(f"unknown controller {unknown[0]!r} (controllers: "
                                  f"{', '.join(CONTROLLERS)})")
        if not 0.0 < self.physics_step <= 0.01:
            raise SimulationError("the physics step must be in (0, 0.01] s")
        ratio = self.control_period / self.physics_step
        if not 0.0 < self.control_period <= 0.1 or abs(ratio - round(ratio)) > 1e-6:
            raise SimulationError("the control period must be a whole number of physics steps "
                                  "and at most 0.1 s")
        if not 0.0 <= self.settle <= 60.0:
            raise SimulationError("settle must be in [0, 60] s")
        if not 0.0 <= self.roughness <= 0.2:
            raise SimulationError("roughness must be in [0, 0.2] m")

    def enabled(self, name: str) -> bool:
        return name not in self.disable


@dataclass(frozen=True)
class Event:
    t: float
    kind: str
    step: int
    detail: str


@dataclass
class SimLog:
    """What the simulation recorded, one row per control period (arrays grow as needed)."""

    n: int = 0
    cap: int = 0
    arrays: dict[str, np.ndarray] = field(default_factory=dict)

    def allocate(self, cap: int, widths: dict[str, int]) -> None:
        self.cap = cap
        self.arrays = {k: np.full((cap, w), np.nan) for k, w in widths.items()}

    def row(self) -> int:
        if self.n == self.cap:
            self.cap *= 2
            for k, a in self.arrays.items():
                b = np.full((self.cap, a.shape[1]), np.nan)
                b[:self.n] = a[:self.n]
                self.arrays[k] = b
        self.n += 1
        return self.n - 1

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key][:self.n]


@dataclass
class SimResult:
    """The outcome of a run: the log, the events, and the verdict."""

    plan: Plan
    model: RobotModel
    options: SimOptions
    terrain: tuple[Bump, ...]
    log: SimLog
    events: list[Event]
    fell: bool
    interrupted: bool
    steps_done: int
    wall_time: float
    nominal_height: float
    joint_names: tuple[str, ...]
    actuator_names: tuple[str, ...]
    records: tuple = ()

    @property
    def t(self) -> np.ndarray:
        return self.log["t"][:, 0]

    @property
    def sim_time(self) -> float:
        return float(self.t[-1]) if self.log.n else 0.0

    def summary(self) -> dict[str, float]:
        pel = self.log["pelvis"]
        dist = float(np.hypot(*(pel[-1, :2] - pel[0, :2]))) if len(pel) else 0.0
        tilt = self.log["tilt"][:, 0]
        holds = [e for e in self.events if e.kind == "landing_hold_end"]
        margin = self.log["zmp"][:, 2]
        ss = self.log["support"][:, 0] != 0
        single = margin[ss & np.isfinite(margin)]
        return {"distance": dist, "steps": float(self.steps_done),
                "sim_time": self.sim_time, "landing_holds": float(len(holds)),
                "hold_time": float(sum(float(e.detail.split("waited ")[1].split(" s")[0])
                                       for e in holds)) if holds else 0.0,
                "max_tilt": float(np.nanmax(tilt)) if len(tilt) else 0.0,
                "zmp_margin": float(np.min(single)) if single.size else math.nan,
                "zmp_margin_p05": float(np.percentile(single, 5)) if single.size else math.nan,
                "fell": float(self.fell), "speed": dist / self.sim_time if self.sim_time else 0.0,
                "realtime": self.sim_time / self.wall_time if self.wall_time else math.inf}


def _scene_for(model: RobotModel) -> str:
    return builtin_scene() if model.path == builtin_path() else model.path


class Simulator:
    """One closed-loop run of a plan on a model (see the module doc)."""

    def __init__(self, plan: Plan, model: RobotModel, options: SimOptions | None = None) -> None:
        import mujoco

        self.mujoco = mujoco
        self.plan = plan
        self.model = model
        self.options = opt = options or SimOptions()
        self.config = gait_config(plan, model)
        terrain = tuple(plan.terrain) + tuple(opt.bumps)
        if opt.seed is not None:
            length = abs(sum(s.stride for s in plan.steps)) / 2.0 + 0.5
            terrain += random_course(opt.seed, length, opt.roughness)
        self.terrain = terrain
        self.mj = build_scene(_scene_for(model), terrain)
        self.mj.opt.timestep = opt.physics_step
        self.data = mujoco.MjData(self.mj)
        self.nsub = int(round(opt.control_period / opt.physics_step))
        m = self.mj

        def sensor(name: str) -> int:
            i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
            if i < 0:
                raise SimulationError(f"{model.path}: the model has no sensor {name!r}")
            return int(m.sensor_adr[i])

        def site(name: str) -> int:
            i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
            if i < 0:
                raise SimulationError(f"{model.path}: the model has no site {name!r}")
            return i

        self.ft_force = {s: sensor(f"{s}_ft_force") for s in SIDES}
        self.ft_torque = {s: sensor(f"{s}_ft_torque") for s in SIDES}
        self.ft_site = {s: site(f"{s}_ft") for s in SIDES}
        self.gyro, self.accel = sensor("imu_gyro"), sensor("imu_accel")
        self.ankle_body = {s: int(m.jnt_bodyid[mujoco.mj_name2id(
            m, mujoco.mjtObj.mjOBJ_JOINT, LEG_JOINTS[s][5])]) for s in SIDES}
        self.sole_geoms = {s: {g for g in range(m.ngeom)
                               if self._below(m, int(m.geom_bodyid[g]), self.ankle_body[s])
                               and (m.geom_contype[g] or m.geom_conaffinity[g])}
                           for s in SIDES}
        self.ft_depth = {}
        for s in SIDES:
            # height of the sensor above the sole (the CoP plane), in the foot frame
            self.ft_depth[s] = float(model.legs[s].sole + m.site_pos[self.ft_site[s]][2])
        self.joint_names = model.joint_names
        self.qadr = np.array([m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]
                              for n in self.joint_names])
        self.vadr = np.array([m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]
                              for n in self.joint_names])
        self.actuator_names = tuple(m.actuator(i).name for i in range(m.nu))
        act_joint = [m.joint(m.actuator_trnid[i, 0]).name for i in range(m.nu)]
        leg_index = {n: (s, k) for s in SIDES for k, n in enumerate(LEG_JOINTS[s])}
        missing = [n for n in act_joint if n not in leg_index]
        if missing:
            raise SimulationError(f"{model.path}: actuator on {missing[0]}, not a leg joint")
        self.act_map = [leg_index[n] for n in act_joint]
        self.act_of_joint = {n: i for i, n in enumerate(act_joint)}
        self.act_joint_index = np.array([self.joint_names.index(n) for n in act_joint])
        self.passive_stiff = np.array([m.jnt_stiffness[mujoco.mj_name2id(
            m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in self.joint_names])
        self.legs = model.legs

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _below(m, body: int, ancestor: int) -> bool:
        while body > 0:
            if body == ancestor:
                return True
            body = int(m.body_parentid[body])
        return False

    def _initial_state(self) -> None:
        mujoco = self.mujoco
        gen = WalkGenerator(self.config)
        gen.push(self.plan.steps[0])
        pos = gen.sample(0.0)[None].copy()
        q0 = solve_joints(self.model, np.zeros(1), pos).qpos()[0]
        d = self.data
        mujoco.mj_resetData(self.mj, d)
        d.qpos[:7] = q0[:7]
        for i, n in enumerate(self.joint_names):
            d.qpos[self.qadr[i]] = q0[7 + i]
        for i, (side, k) in enumerate(self.act_map):
            d.ctrl[i] = q0[7 + self.joint_names.index(LEG_JOINTS[side][k])]
        mujoco.mj_forward(self.mj, d)

    def _ground_offset(self, side: str) -> float:
        """The height of the ground a foot touches, relative to the plan's ground (m): the
        mean height of the sole's contact points (so a tilted foot does not read as a bump),
        within the reach limits; the ankle point's height when there is no contact."""
        d = self.data
        zs = [d.contact[i].pos[2] for i in range(d.ncon)
              if d.contact[i].geom1 in self.sole_geoms[side]
              or d.contact[i].geom2 in self.sole_geoms[side]]
        if zs:
            z = float(sum(zs) / len(zs))
        else:
            z = float(d.xpos[self.ankle_body[side]][2]) - self.config.ankle_height
        return min(max(z, -self.options.timing_gains.max_reach), 0.1)

    def _wrench(self, side: str) -> tuple[float, float, float, float, float, float]:
        """The ground's wrench on the foot at the F/T sensor, in the sensor frame
        (MuJoCo reports the leg's wrench on the foot: the opposite sign)."""
        sd = self.data.sensordata
        a, b = self.ft_force[side], self.ft_torque[side]
        return (-sd[a], -sd[a + 1], -sd[a + 2], -sd[b], -sd[b + 1], -sd[b + 2])

    # ------------------------------------------------------------------ the loop
    def run(self, progress: Callable[[float, float], None] | None = None,
            should_stop: Callable[[], bool] | None = None) -> SimResult:
        """Simulate to the end of the plan, a fall, or ``KeyboardInterrupt`` (which ends the
        run with what was simulated, ``interrupted=True``)."""
        mujoco, m, d, opt = self.mujoco, self.mj, self.data, self.options
        cfg = self.config
        self._initial_state()
        gen = WalkGenerator(cfg)
        steps = list(self.plan.steps)
        gen.push(steps[0])
        pending = steps[1:]
        dt = opt.control_period
        damping = {s: Damping(opt.damping_gains) for s in SIDES}
        landing = {s: LandingOrientation(opt.landing_gains) for s in SIDES}
        timing = LandingTiming(opt.timing_gains)
        zmpc = ZmpControl(opt.zmp_gains)
        use = {name: opt.enabled(name) for name in CONTROLLERS}
        nj = len(self.joint_names)
        log = SimLog()
        cap = int((self.plan.duration + opt.settle) / dt * 1.2) + 100
        log.allocate(cap, {"t": 1, "sched": 1, "pelvis": 6, "ankle_left": 3, "ankle_right": 3,
                           "qpos": m.nq, "jpos": nj, "jvel": nj, "jeff": nj, "cmd": m.nu,
                           "ft_left": 6, "ft_right": 6, "zmp": 3, "ref": 12, "imu": 6,
                           "ctrl": 10, "tilt": 1, "support": 1, "zmpoff": 2})
        events: list[Event] = []
        fell = interrupted = False
        complete = 0
        t_sched = 0.0
        checked_landing = -1
        next_check = 0
        hold_total = 0.0
        settle_time = opt.settle
        offset = {"left": 0.0, "right": 0.0}     # ground height found under each foot
        offset_from = {"left": 0.0, "right": 0.0}
        touching = {"left": True, "right": True}
        was_touching = dict(touching)
        early: dict[str, float | None] = {"left": None, "right": None}
        q_leg = {s: np.empty(6) for s in SIDES}
        ref = np.empty(12)
        Rz = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        Ra = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        p_pel, p_ank = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        steps_done = 0
        nominal_z = cfg.height
        gm = 9.81 * self.model.mass
        events.append(Event(0.0, "start", -1, f"{len(steps)} steps; controllers: " + (
            ", ".join(c for c in CONTROLLERS if use[c]) or "none")))
        t0_wall = wallclock.perf_counter()
        last_report = t0_wall
        try:
            while True:
                # ---------------- sense
                w = {s: self._wrench(s) for s in SIDES}
                for s in SIDES:
                    touching[s] = w[s][2] > timing.g.contact_force
                zx = zy = 0.0
                fz_total = 0.0
                for s in SIDES:
                    fx, fy, fz, tx, ty, _ = w[s]
                    if fz > 0.02 * gm:
                        dd = self.ft_depth[s]
                        px, py = (-ty - fx * dd) / fz, (tx - fy * dd) / fz
                        sid = self.ft_site[s]
                        R = d.site_xmat[sid]
                        sp = d.site_xpos[sid]
                        wx = sp[0] + R[0] * px + R[1] * py - R[2] * dd
                        wy = sp[1] + R[3] * px + R[4] * py - R[5] * dd
                        zx += wx * fz
                        zy += wy * fz
                        fz_total += fz
                if fz_total > 0.0:
                    zx /= fz_total
                    zy /= fz_total
                else:
                    zx = zy = math.nan

                # ---------------- schedule (landing timing)
                gen.sample(t_sched)
                kind, k_step, swing = gen.swing_at(t_sched)
                if pending and gen.queued == 0:
                    gen.push(pending.pop(0))
                if next_check < len(gen.records) and \
                        t_sched >= gen.records[next_check].t2 - 1e-9:
                    rec = gen.records[next_check]
                    checked_landing = next_check
                    next_check += 1
                    if early[rec.swing] is not None:
                        offset[rec.swing] = offset_from[rec.swing] = early[rec.swing]
                        early[rec.swing] = None
                    elif use["landing_timing"] and touching[rec.swing]:
                        # landed: the foot now stands where it is (a bump, a shallow dip)
                        found = self._ground_offset(rec.swing)
                        if abs(found) < GROUND_DEADBAND:   # flat ground: the plan's height
                            found = 0.0
                        offset[rec.swing] = offset_from[rec.swing] = found
                    elif use["landing_timing"]:
                        timing.start()
                        events.append(Event(d.time, "landing_hold_start", rec.index,
                                            f"{rec.swing} foot not on the ground at the end "
                                            "of its swing"))
                if timing.holding:
                    sw_side = gen.records[checked_landing].swing
                    hold_ended = timing.update(touching[sw_side], dt)
                    if hold_ended:
                        found = self._ground_offset(sw_side) if touching[sw_side] \
                            else -timing.reach
                        if abs(found) < GROUND_DEADBAND:
                            found = 0.0
                        offset[sw_side] = offset_from[sw_side] = found
                        kind_end = "landing_hold_timeout" if timing.timed_out else \
                            "landing_hold_end"
                        events.append(Event(d.time, kind_end, checked_landing,
                                            f"waited {timing.waited:.3f} s, reached "
                                            f"{timing.reach * 1000:.1f} mm lower"))
                        if kind_end == "landing_hold_timeout":
                            events.append(Event(d.time, "landing_hold_end", checked_landing,
                                                f"waited {timing.waited:.3f} s, reached "
                                                f"{timing.reach * 1000:.1f} mm lower "
                                                "(gave up)"))

                pos = gen.sample(t_sched)
                ref[:] = pos
                kind, k_step, swing = gen.swing_at(t_sched)
                # ground offsets: the swing foot blends its offset back to 0 over its swing
                for s in SIDES:
                    base = _BASE[s]
                    if swing == s and k_step >= next_check:   # lifted, not yet landed
                        rec = gen.records[k_step]
                        # back to the plan's height over the first part of the swing, while
                        # the foot has hardly moved forward (so it clears the pit's edge)
                        u = min(max((t_sched - rec.t1) / (rec.t2 - rec.t1) / OFFSET_BLEND,
                                    0.0), 1.0)
                        blend = u - math.sin(2 * math.pi * u) / (2 * math.pi)
                        offset[s] = offset_from[s] * (1.0 - blend)
                    elif swing != s:
                        offset_from[s] = offset[s]
                    ref[base + 2] += offset[s]
                    # early touch-down (a bump): the foot stops where it met the ground
                    if swing == s and k_step >= next_check:
                        rec_s = gen.records[k_step]
                        u_s = (t_sched - rec_s.t1) / (rec_s.t2 - rec_s.t1)
                        if early[s] is None and touching[s] and u_s > 0.5 and \
                                self._ground_offset(s) >= GROUND_DEADBAND:
                            early[s] = self._ground_offset(s)
                            events.append(Event(d.time, "early_touch_down", k_step,
                                                f"{s} foot met the ground {early[s] * 1000:+.1f}"
                                                " mm from the plan's height before the end of "
                                                "its swing"))
                        if early[s] is not None:
                            ref[base + 2] = max(ref[base + 2], cfg.ankle_height + early[s])
                if timing.holding:
                    ref[_BASE[gen.records[checked_landing].swing] + 2] -= timing.reach
                # ZMP controller: double support at the stop
                at_rest = gen.stopped and t_sched >= gen.end_time - 1e-9
                zmp_on = use["zmp"] and at_rest
                if zmp_on:
                    # the centre of the soles as they stand (measured), not as planned
                    la, ra = d.xpos[self.ankle_body["left"]], d.xpos[self.ankle_body["right"]]
                    lx, ly, rx, ry = la[0], la[1], ra[0], ra[1]
                    yaw = 0.5 * (ref[LEFT + 3] + ref[RIGHT + 3])
                    fwd = 0.5 * (self.model.sole_center["left"] + self.model.sole_center["right"])
                    want_x = 0.5 * (lx + rx) + fwd * math.cos(yaw)
                    want_y = 0.5 * (ly + ry) + fwd * math.sin(yaw)
                    zmpc.update(zx, zy, want_x, want_y, True, dt)
                else:
                    zmpc.active = False
                ref_pel_x = ref[PELVIS] + zmpc.dx
                ref_pel_y = ref[PELVIS + 1] + zmpc.dy

                # ---------------- kinematics and ankle controllers
                yaw = ref[PELVIS + 3]
                c, s_ = math.cos(yaw), math.sin(yaw)
                Rz[0][0], Rz[0][1], Rz[1][0], Rz[1][1] = c, -s_, s_, c
                p_pel[0], p_pel[1], p_pel[2] = ref_pel_x, ref_pel_y, ref[PELVIS + 2]
                for s in SIDES:
                    base = _BASE[s]
                    ya = ref[base + 3]
                    ca, sa = math.cos(ya), math.sin(ya)
                    Ra[0][0], Ra[0][1], Ra[1][0], Ra[1][1] = ca, -sa, sa, ca
                    p_ank[0], p_ank[1], p_ank[2] = ref[base], ref[base + 1], ref[base + 2]
                    leg_ik_tick(self.legs[s], p_pel, Rz, p_ank, Ra, q_leg[s])
                    support = swing != s or early[s] is not None
                    fx, fy, fz, tx, ty, _ = w[s]
                    if touching[s] and not was_touching[s]:
                        landing[s].touch_down()
                    if use["damping"]:
                        damping[s].update(tx, ty, support and touching[s], dt)
                    if use["landing_orientation"]:
                        landing[s].update(tx, ty, support and touching[s], dt)
                    q_leg[s][5] += damping[s].roll + landing[s].roll
                    q_leg[s][4] += damping[s].pitch + landing[s].pitch
                    was_touching[s] = touching[s]
                for i, (s, k) in enumerate(self.act_map):
                    d.ctrl[i] = q_leg[s][k]

                # ---------------- log (state at the start of this period, and the commands)
                r = log.row()
                A = log.arrays
                A["t"][r, 0] = d.time
                A["sched"][r, 0] = t_sched
                qp = d.qpos
                A["qpos"][r] = qp
                w_, x_, y_, z_ = qp[3], qp[4], qp[5], qp[6]
                roll = math.atan2(2 * (w_ * x_ + y_ * z_), 1 - 2 * (x_ * x_ + y_ * y_))
                pitch = math.asin(max(-1.0, min(1.0, 2 * (w_ * y_ - z_ * x_))))
                yaw_m = math.atan2(2 * (w_ * z_ + x_ * y_), 1 - 2 * (y_ * y_ + z_ * z_))
                A["pelvis"][r] = (qp[0], qp[1], qp[2], roll, pitch, yaw_m)
                tilt = 2.0 * math.asin(min(1.0, math.hypot(x_, y_)))
                A["tilt"][r, 0] = tilt
                A["ankle_left"][r] = d.xpos[self.ankle_body["left"]]
                A["ankle_right"][r] = d.xpos[self.ankle_body["right"]]
                A["jpos"][r] = qp[self.qadr]
                A["jvel"][r] = d.qvel[self.vadr]
                # passive joints: the spring's torque; actuated ones: the servo's force
                eff = A["jeff"][r]
                np.multiply(self.passive_stiff, A["jpos"][r], out=eff)
                eff *= -1.0
                eff[self.act_joint_index] = d.actuator_force
                A["cmd"][r] = d.ctrl
                A["ft_left"][r] = w["left"]
                A["ft_right"][r] = w["right"]
                A["zmp"][r, 0], A["zmp"][r, 1] = zx, zy
                A["ref"][r] = ref          # the ZMP controller's offset is in "zmpoff"
                A["imu"][r, :3] = d.sensordata[self.gyro:self.gyro + 3]
                A["imu"][r, 3:] = d.sensordata[self.accel:self.accel + 3]
                A["ctrl"][r] = (damping["left"].roll, damping["left"].pitch,
                                damping["right"].roll, damping["right"].pitch,
                                landing["left"].roll, landing["left"].pitch,
                                landing["right"].roll, landing["right"].pitch,
                                1.0 if timing.holding else 0.0, 1.0 if zmpc.active else 0.0)
                A["support"][r, 0] = 0 if swing is None else (1 if swing == "right" else 2)
                A["zmpoff"][r, 0], A["zmpoff"][r, 1] = zmpc.dx, zmpc.dy
                complete = log.n          # this row is whole (Ctrl-C may strike anywhere)
                steps_done = next_check

                # ---------------- fall?
                if tilt > opt.fall_tilt or qp[2] < opt.fall_height * nominal_z:
                    fell = True
                    events.append(Event(d.time, "fall", k_step,
                                        f"tilt {math.degrees(tilt):.1f} deg, pelvis height "
                                        f"{qp[2]:.3f} m"))
                    break
                if at_rest:
                    steps_done = len(gen.records)
                    if d.time >= gen.end_time + settle_time + hold_total - 1e-9:
                        break

                # ---------------- advance
                mujoco.mj_step(m, d, self.nsub)
                if timing.holding:
                    hold_total += dt
                else:
                    # the schedule keeps the control grid: a landing is checked on the first
                    # tick at or after its t2 (the swing foot stands still there already)
                    t_sched = min(t_sched + dt, gen.end_time) if gen.stopped else t_sched + dt
                now = wallclock.perf_counter()
                if progress is not None and now - last_report > 0.1:
                    progress(d.time, now - t0_wall)
                    last_report = now
                if should_stop is not None and should_stop():
                    interrupted = True
                    break
        except KeyboardInterrupt:
            interrupted = True
            log.n = complete              # drop a row the interrupt left half-written
            events.append(Event(d.time, "interrupted", -1, "Ctrl-C"))
        wall = wallclock.perf_counter() - t0_wall
        outcome = "fell" if fell else ("interrupted" if interrupted else "finished")
        events.append(Event(d.time, "end", steps_done, f"{outcome} after {steps_done} of "
                                                      f"{len(steps)} steps"))
        self._margins(log)
        return SimResult(plan=self.plan, model=self.model, options=opt, terrain=self.terrain,
                         log=log, events=events, fell=fell, interrupted=interrupted,
                         steps_done=steps_done, wall_time=wall, nominal_height=nominal_z,
                         joint_names=self.joint_names, actuator_names=self.actuator_names,
                         records=tuple(gen.records))

    def _margins(self, log: SimLog) -> None:
        """Measured ZMP margin to the polygon of the soles that touch (third zmp column).

        The polygon is built once per stretch of samples with the same loaded feet at the
        same place (to the millimetre), and the distances computed for the stretch at once.
        """
        from .zmp import _hull, signed_distance

        n = log.n
        if n == 0:
            return
        A = log.arrays
        soles = {s: self.model.sole_polygon(s) for s in SIDES}
        threshold = self.options.timing_gains.contact_force
        loaded = np.stack([A["ft_left"][:n, 2] > threshold, A["ft_right"][:n, 2] > threshold], 1)
        feet = np.concatenate([A["ankle_left"][:n, :2], A["ref"][:n, LEFT + 3:LEFT + 4],
                               A["ankle_right"][:n, :2], A["ref"][:n, RIGHT + 3:RIGHT + 4]], 1)
        # only the loaded feet shape the polygon: a swinging foot's motion starts no stretch
        mask = np.repeat(loaded, 3, axis=1)
        key = np.concatenate([loaded, np.where(mask, np.round(feet * 1000.0), 0.0)], 1)
        change = np.flatnonzero(np.any(np.diff(key, axis=0) != 0, axis=1)) + 1
        zmp = A["zmp"][:n, :2]
        for seg in np.split(np.arange(n), change):
            r = seg[0]
            pts = []
            for j, side in enumerate(SIDES):
                if loaded[r, j]:
                    x, y, yaw = feet[r, 3 * j], feet[r, 3 * j + 1], feet[r, 3 * j + 2]
                    c, s_ = math.cos(yaw), math.sin(yaw)
                    pts.append(soles[side] @ np.array([[c, s_], [-s_, c]]) + (x, y))
            ok = seg[np.isfinite(zmp[seg, 0])]
            if pts and ok.size:
                poly = _hull(np.concatenate(pts))
                if len(poly) >= 3:
                    A["zmp"][ok, 2] = signed_distance(zmp[ok], poly)
