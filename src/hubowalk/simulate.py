"""Closed-loop walking in MuJoCo: the online generator, the leg kinematics, the paper's
controllers and the position servos, over terrain, tick by tick.

Every control period (10 ms by default, the HUBO walking control period) the loop

1. senses (:mod:`sensing`): the ankle F/T sensors, the feet's contact, the measured ZMP;
2. schedules (:mod:`landing`): samples the online generator at the schedule time, checks a
   due landing, holds the schedule while a foot searches for the ground (landing timing), and
   moves each foot to the ground it found;
3. controls (:mod:`control`): the pelvis-stage controllers (ZMP), the leg inverse kinematics,
   then the ankle-stage controllers (damping, landing orientation); the joint position
   commands go to the servos;
4. records (:mod:`recording`) and checks for a fall (:mod:`falls`);
5. steps the physics (1 ms by default) to the next control period.

A simulation is a deterministic function of its plan, terrain, seed and options.
"""

from __future__ import annotations

import math
import operator
import struct
import time as wallclock
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .compliance import ComplianceFeedForward, LegLoads
from .control import (
    Controller,
    DampingControl,
    DcmPelvisControl,
    LandingOrientationControl,
    StepPlacementControl,
    Tick,
    TorsoAttitudeControl,
    ZmpPelvisControl,
)
from .controllers import (
    CONTROLLERS,
    OPT_IN,
    AttitudeGains,
    DampingGains,
    LandingGains,
    TimingGains,
    ZmpGains,
)
from .dcm import DcmGains
from .errors import HubowalkError
from .events import Event
from .falls import FallDetector, fall_cause
from .feedforward import FeedForwardError, VelocityFeedForward
from .gait import LEFT, PELVIS, RIGHT, WalkGenerator
from .joints import solve_joints
from .kinematics import leg_ik_tick_yaw, yaw_tick_constants
from .landing import AHEAD, LandingScheduler
from .model import LEG_JOINTS, RobotModel, builtin_path, builtin_scene
from .placement import PlacementGains
from .plan import Plan
from .recording import LogLevel, MarginMeter, Recorder, SimLog
from .sensing import Reading, SensorError, Sensors
from .sides import SIDES, Side
from .simscene import build_scene, footholds, ground_under, random_course
from .support import SupportControl, SupportGains
from .swing import SwingGains, SwingHeight, SwingLevel
from .terrain import Bump

__all__ = ["Event", "SimLog", "SimOptions", "SimResult", "SimulationError", "Simulator"]


class SimulationError(HubowalkError):
    """Bad simulation options (an unknown controller, a control period that is not a whole
    number of physics steps, ...)."""


@dataclass(frozen=True)
class SimOptions:
    """How to simulate. Times in seconds, angles in radians."""

    control_period: float = 0.01
    physics_step: float = 0.001
    disable: frozenset[str] = frozenset()
    #: the opt-in controllers (:data:`~hubowalk.controllers.OPT_IN`) to run
    enable: frozenset[str] = frozenset()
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
    attitude_gains: AttitudeGains = field(default_factory=AttitudeGains)
    placement_gains: PlacementGains = field(default_factory=PlacementGains)
    dcm_gains: DcmGains = field(default_factory=DcmGains)
    support_gains: SupportGains = field(default_factory=SupportGains)
    swing_gains: SwingGains = field(default_factory=SwingGains)

    def __post_init__(self) -> None:
        unknown = sorted(set(self.disable) - set(CONTROLLERS))
        if unknown:
            raise SimulationError(f"unknown controller {unknown[0]!r} (controllers: "
                                  f"{', '.join(CONTROLLERS)})")
        unknown = sorted(set(self.enable) - set(OPT_IN))
        if unknown:
            raise SimulationError(f"{unknown[0]!r} is not an opt-in controller (opt-in: "
                                  f"{', '.join(OPT_IN)})")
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
        return name not in self.disable and (name not in OPT_IN or name in self.enable)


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
    hold_times: tuple[float, ...] = ()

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
        margin = self.log["zmp"][:, 2]
        ss = self.log["support"][:, 0] != 0
        single = margin[ss & np.isfinite(margin)]
        return {"distance": dist, "steps": float(self.steps_done),
                "sim_time": self.sim_time, "landing_holds": float(len(self.hold_times)),
                "hold_time": float(sum(self.hold_times)),
                "max_tilt": float(np.nanmax(tilt)) if len(tilt) else 0.0,
                "zmp_margin": float(np.min(single)) if single.size else math.nan,
                "zmp_margin_p05": float(np.percentile(single, 5)) if single.size else math.nan,
                "fell": float(self.fell), "speed": dist / self.sim_time if self.sim_time else 0.0,
                "realtime": self.sim_time / self.wall_time if self.wall_time else math.inf}




class _ReadBack:
    """A pelvis-stage controller that moves references in ``tick.ref`` only (``writes_ref``
    without ``keeps_r``), followed by bringing ``tick.r`` (the same as Python floats) up to
    date for the controllers and the loop after it."""

    def __init__(self, controller: Controller) -> None:
        self.controller = controller
        self.name, self.stage = controller.name, controller.stage

    def reset(self) -> None:
        self.controller.reset()

    def update(self, tick: Tick) -> None:
        self.controller.update(tick)
        tick.r = tick.ref.tolist()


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
        self.config = model.gait_config(plan)
        terrain = tuple(plan.terrain) + tuple(opt.bumps)
        if opt.seed is not None:      # along the plan's own footholds and swing paths
            terrain += random_course(opt.seed, footholds(plan, self.config), opt.roughness)
        self.terrain = terrain
        self.mj = m = build_scene(_scene_for(model), terrain)
        m.opt.timestep = opt.physics_step
        self.data = mujoco.MjData(m)
        self.nsub = int(round(opt.control_period / opt.physics_step))
        try:
            self.sensors = Sensors(m, model, opt.timing_gains.contact_force)
        except SensorError as exc:
            raise SimulationError(str(exc)) from None
        self.joint_names = model.joint_names

        def joint(n: str) -> int:
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)

        self.qadr = np.array([m.jnt_qposadr[joint(n)] for n in self.joint_names])
        self.vadr = np.array([m.jnt_dofadr[joint(n)] for n in self.joint_names])
        self.actuator_names = tuple(m.actuator(i).name for i in range(m.nu))
        act_joint = [m.joint(m.actuator_trnid[i, 0]).name for i in range(m.nu)]
        leg_index = {n: (s, k) for s in SIDES for k, n in enumerate(LEG_JOINTS[s])}
        missing = [n for n in act_joint if n not in leg_index]
        if missing:
            raise SimulationError(f"{model.path}: actuator on {missing[0]}, not a leg joint")
        #: (side, joint index in the leg) of each actuator
        self.act_map = [leg_index[n] for n in act_joint]
        self.act_joint_index = np.array([self.joint_names.index(n) for n in act_joint])
        self.passive_stiff = np.array([m.jnt_stiffness[joint(n)] for n in self.joint_names])
        self.legs = model.legs

    def _initial_state(self, soles: dict[str, np.ndarray] | None = None) -> None:
        """Set the robot down on its course in the plan's first pose (``soles``: each sole's
        polygon, :meth:`RobotModel.sole_polygon`, if already at hand)."""
        mujoco = self.mujoco
        gen = WalkGenerator(self.config)
        gen.extend(self.plan.steps[:AHEAD])
        pos = gen.sample(0.0)[None].copy()
        # the robot is set down on its course: each foot on the ground under its sole
        self.start_ground = {}
        for side, base in (("left", LEFT), ("right", RIGHT)):
            P = soles[side] if soles is not None else self.model.sole_polygon(side)
            sole = (float(P[:, 0].max()), float(-P[:, 0].min()),
                    float(P[:, 1].max() - P[:, 1].min()))
            h = ground_under(self.terrain, float(pos[0, base]), float(pos[0, base + 1]),
                             float(pos[0, base + 3]), sole) if self.terrain else 0.0
            self.start_ground[side] = h
            pos[0, base + 2] += h
        q0 = solve_joints(self.model, np.zeros(1), pos).qpos()[0]
        d = self.data
        mujoco.mj_resetData(self.mj, d)
        d.qpos[:7] = q0[:7]
        for i in range(len(self.joint_names)):
            d.qpos[self.qadr[i]] = q0[7 + i]
        for i, (side, k) in enumerate(self.act_map):
            d.ctrl[i] = q0[7 + self.joint_names.index(LEG_JOINTS[side][k])]
        mujoco.mj_forward(self.mj, d)

    def _com_offset(self) -> tuple[float, float]:
        """Where the centre of mass stands from the pelvis point in the pelvis frame (m;
        forward, left), in the current state."""
        d = self.data
        dx, dy = (d.subtree_com[1][:2] - d.xpos[1][:2]).tolist()
        R = d.xmat[1]
        return (float(R[0] * dx + R[3] * dy), float(R[1] * dx + R[4] * dy))

    def _soles(self) -> dict[Side, tuple[float, float, float, float]]:
        """Each sole's (back, front, right, left) extent about its ankle point (m)."""
        out: dict[Side, tuple[float, float, float, float]] = {}
        for s in SIDES:
            p = self.model.sole_polygon(s)             # (M, 2)
            out[s] = (float(p[:, 0].min()), float(p[:, 0].max()), float(p[:, 1].min()),
                      float(p[:, 1].max()))
        return out

    def controllers(self) -> dict[str, Controller]:
        """A fresh instance of every controller of the loop, by name (the pelvis stage, then
        the ankle stage, each in the order it runs)."""
        opt = self.options
        return {"zmp": ZmpPelvisControl(opt.zmp_gains, self.sensors.ankle_body,
                                        self.model.sole_center, LEFT + 3, RIGHT + 3),
                "compliance": ComplianceFeedForward(
                    self.mj, LegLoads(self.mj), self.model.mass,
                    float(self.data.subtree_com[1][2]) - 0.5 * sum(self.start_ground.values()),
                    self.config.ankle_height, self.sensors.ankle_body,
                    com_offset=self._com_offset()),
                "damping": DampingControl(opt.damping_gains),
                "landing_orientation": LandingOrientationControl(opt.landing_gains),
                "torso_attitude": TorsoAttitudeControl(opt.attitude_gains),
                "support": SupportControl(opt.support_gains, self.sensors.ft_site,
                                          self.sensors.ft_depth, self._soles(), self.model.mass,
                                          self.config.height, PELVIS),
                "step_placement": StepPlacementControl(opt.placement_gains,
                                                       self.sensors.ankle_body,
                                                       self.config.height, PELVIS),
                "dcm": DcmPelvisControl(opt.dcm_gains, self.sensors.ankle_body,
                                        self.config.height, PELVIS),
                "swing_height": SwingHeight(opt.swing_gains),
                "swing_level": SwingLevel(opt.swing_gains, self.sensors.ft_site)}

    # ------------------------------------------------------------------ the loop
    def run(self, progress: Callable[[float, float], None] | None = None,
            should_stop: Callable[[], bool] | None = None, log: LogLevel = "full",
            on_chunk: Callable[[SimResult, int, int], None] | None = None,
            chunk_time: float = 1.0) -> SimResult:
        """Simulate to the end of the plan, a fall, or ``KeyboardInterrupt`` (which ends the
        run with what was simulated, ``interrupted=True``).

        ``log="none"`` keeps only what :meth:`SimResult.summary` needs (see
        :mod:`recording`); the run itself is the same. ``on_chunk(so_far, a, b)`` is called
        every ``chunk_time`` seconds of simulated time with the run so far and the range of
        its log rows that are new and complete (measured margins included): the hook of a
        log written as the run goes (:class:`hubowalk.simlog.SimStream`)."""
        mujoco, m, d, opt = self.mujoco, self.mj, self.data, self.options
        # (M, 2) each, once a run
        soles: dict[str, np.ndarray] = {s: self.model.sole_polygon(s) for s in SIDES}
        self._initial_state(soles)
        steps = list(self.plan.steps)
        gen = WalkGenerator(self.config)
        gen.extend(steps[:AHEAD])
        events: list[Event] = []
        dt = opt.control_period
        schedule = LandingScheduler(gen, steps[AHEAD:], self.sensors, self.config.ankle_height,
                                    opt.timing_gains, opt.enabled("landing_timing"), dt, events,
                                    9.81 * self.model.mass if opt.enabled("load_transfer")
                                    else None, ground_found=opt.enabled("ground_found"))
        schedule.stand_on(self.start_ground)
        controllers = self.controllers()
        # each leg's six joint commands, Python floats (the same arithmetic as numpy's)
        q_l, q_r = [0.0] * 6, [0.0] * 6
        # the planned motion's velocity into the servos (feedforward.py): it reads the generator
        # and, in the ankle stage, the inverse kinematics' commands of this tick
        if opt.enabled("velocity_feedforward"):
            try:
                controllers["velocity_feedforward"] = VelocityFeedForward(
                    gen, self.model, m, dt, ik=(q_l, q_r))
            except FeedForwardError as exc:
                raise SimulationError(str(exc)) from None
        pelvis_stage = [c for c in controllers.values()
                        if c.stage == "pelvis" and opt.enabled(c.name)]
        ankle_stage = [c for c in controllers.values()
                       if c.stage == "ankle" and opt.enabled(c.name)]
        cap = int((self.plan.duration + opt.settle) / dt * 1.2) + 100
        recorder = Recorder(self, cap, log, controllers)
        falls = FallDetector(opt.fall_tilt, opt.fall_height * self.config.height)
        reading = Reading()
        ref = np.empty(12)
        tick = Tick(d, reading, schedule, ref, dt)
        # each leg's constants of the IK tick, the indices of its ankle's x, y, z, yaw in the
        # references, its commands
        legs_ik = tuple((yaw_tick_constants(self.legs[s]), b, b + 1, b + 2, b + 3, q)
                        for s, b, q in (("left", LEFT, q_l), ("right", RIGHT, q_r)))
        i_x, i_y, i_z, i_yaw = PELVIS, PELVIS + 1, PELVIS + 2, PELVIS + 3
        # the 12 commands (left leg, then right) in the actuators' order: the right leg's
        # then the left's (KHR-3), or any order
        order = [(0 if s == "left" else 6) + k for s, k in self.act_map]
        right_left = order == list(range(6, 12)) + list(range(6))
        act_order, add = operator.itemgetter(*order), operator.add
        ankle_roll, ankle_pitch = tick.ankle_roll, tick.ankle_pitch
        sensors, cos, sin = self.sensors, math.cos, math.sin
        # what a controller adds to any leg joint (compliance), (12,) left leg then right,
        # only when one that does is on
        q_add = (np.zeros(12) if any(getattr(c, "adds_q", False) for c in ankle_stage)
                 else None)
        tick.q = q_add
        # a pelvis-stage controller that moves a reference in tick.ref only: tick.r follows
        pelvis_run: list[Controller | _ReadBack] = [
            _ReadBack(c) if getattr(c, "writes_ref", False)
            and not getattr(c, "keeps_r", False) else c for c in pelvis_stage]
        # the 12 commands go into MjData's ctrl as native doubles, packed into its memory (the
        # bits ``ctrl[:] = list`` stores, at about half its cost)
        ctrl = d.ctrl
        if ctrl.dtype != np.float64 or not ctrl.flags.c_contiguous or len(ctrl) != 12:
            raise SimulationError(f"{self.model.path}: 12 leg actuators expected")
        set_ctrl = struct.Struct("12d").pack_into
        end_extra = opt.settle
        fell = interrupted = False
        complete = steps_done = 0
        events.append(Event(0.0, "start", -1, f"{len(steps)} steps; controllers: " + (
            ", ".join(c for c in CONTROLLERS if opt.enabled(c)) or "none")))
        margins = MarginMeter(soles,
                              opt.timing_gains.contact_force, LEFT + 3, RIGHT + 3)
        chunk_rows = max(1, int(round(chunk_time / dt)))
        chunked = 0                                  # rows handed to on_chunk so far

        def so_far(wall: float) -> SimResult:
            return SimResult(plan=self.plan, model=self.model, options=opt,
                             terrain=self.terrain, log=recorder.log, events=events, fell=fell,
                             interrupted=interrupted, steps_done=steps_done, wall_time=wall,
                             nominal_height=self.config.height, joint_names=self.joint_names,
                             actuator_names=self.actuator_names, records=tuple(gen.records),
                             hold_times=tuple(schedule.hold_times))

        t0_wall = last_report = wallclock.perf_counter()
        try:
            while True:
                sensors.read(d, reading)
                # ref (12,), and the same as Python floats (which a controller that moves a
                # reference writes too)
                tick.r = r = schedule.update(d, reading, ref)
                # pelvis stage, inverse kinematics, ankle stage
                tick.pelvis_dx = tick.pelvis_dy = 0.0
                for c in pelvis_run:
                    c.update(tick)
                r = tick.r
                # the pelvis and each ankle: its position, its rotation Rz(yaw)
                yaw = r[i_yaw]
                c_, s_ = cos(yaw), sin(yaw)
                px, py, pz = r[i_x] + tick.pelvis_dx, r[i_y] + tick.pelvis_dy, r[i_z]
                for k_leg, a_x, a_y, a_z, a_yaw, q_s in legs_ik:
                    ya = r[a_yaw]
                    leg_ik_tick_yaw(k_leg, px, py, pz, c_, s_, r[a_x], r[a_y], r[a_z],
                                    cos(ya), sin(ya), q_s)
                ankle_roll["left"] = ankle_pitch["left"] = 0.0
                ankle_roll["right"] = ankle_pitch["right"] = 0.0
                if q_add is not None:
                    q_add.fill(0.0)
                for c in ankle_stage:
                    c.update(tick)
                # the 12 commands, left leg then right: the IK's, plus what the ankle stage
                # added to any joint, then to the ankles' roll and pitch (in that order)
                cmd = q_l + q_r if q_add is None else list(map(add, q_l + q_r, q_add.tolist()))
                cmd[5] += ankle_roll["left"]
                cmd[4] += ankle_pitch["left"]
                cmd[11] += ankle_roll["right"]
                cmd[10] += ankle_pitch["right"]
                set_ctrl(ctrl, 0, *(cmd[6:] + cmd[:6] if right_left else act_order(cmd)))

                tilt = recorder.record(d, reading, schedule, r)
                complete = recorder.log.n      # this row is whole (Ctrl-C may strike anywhere)
                steps_done = schedule.checked
                fall = falls.check(reading.time, tilt, reading.pelvis[2], schedule.step)
                if fall is not None:
                    fell = True
                    cause = fall_cause(events, d.time, reading.roll, reading.pitch)
                    events.append(Event(fall.t, "fall", fall.step,
                                        f"{cause.key}: {cause.text}; {fall.detail}"))
                    break
                if schedule.at_rest:
                    steps_done = len(gen.records)
                    if d.time >= gen.end_time + end_extra + schedule.hold_total - 1e-9:
                        break

                mujoco.mj_step(m, d, self.nsub)
                schedule.advance()
                if progress is not None:
                    now = wallclock.perf_counter()
                    if now - last_report > 0.1:
                        progress(d.time, now - t0_wall)
                        last_report = now
                if should_stop is not None and should_stop():
                    interrupted = True
                    break
                if on_chunk is not None and complete - chunked >= chunk_rows:
                    margins.update(recorder.log, chunked, complete)
                    on_chunk(so_far(wallclock.perf_counter() - t0_wall), chunked, complete)
                    chunked = complete
        except KeyboardInterrupt:
            interrupted = True
            recorder.log.n = complete     # drop a row the interrupt left half-written
            events.append(Event(d.time, "interrupted", -1, "Ctrl-C"))
        wall = wallclock.perf_counter() - t0_wall
        outcome = "fell" if fell else ("interrupted" if interrupted else "finished")
        events.append(Event(d.time, "end", steps_done, f"{outcome} after {steps_done} of "
                                                      f"{len(steps)} steps"))
        margins.update(recorder.log, chunked, recorder.log.n)
        return so_far(wall)
