"""What the controllers see each control period: the ankle F/T sensors, the feet's contact and
the ZMP measured from both feet, the torso IMU.

The ZMP of one foot from its F/T sensor (force ``f``, moment ``tau`` of the ground on the foot,
in the sensor frame, the sole a depth ``d`` below the sensor)::

    p_x = (-tau_y - f_x d) / f_z,        p_y = (tau_x - f_y d) / f_z

and the ZMP of both feet is the mean of the feet's ZMPs (in the world frame) weighted by their
normal forces. A foot touches when its normal force is above :data:`CONTACT_FORCE`.

:class:`Sensors` resolves every address once; :meth:`Sensors.read` fills a :class:`Reading`
in place (no allocation on the per-tick path).
"""

from __future__ import annotations

import math
from math import asin, atan2, hypot
from typing import Any

import numpy as np

from .model import LEG_JOINTS, RobotModel, descends
from .sides import SIDES, Side

#: a foot touches the ground above this normal force (N): well above the servo and sensor
#: noise of a swinging foot, a ninth of KHR-3's weight
CONTACT_FORCE = 60.0
#: a foot's ZMP counts towards the measured ZMP above this fraction of the robot's weight
ZMP_LOAD_FRACTION = 0.02


class SensorError(Exception):
    """The model lacks a sensor or site the simulation reads (raised as SimulationError)."""


class Reading:
    """One control period's measurements (overwritten in place every tick).

    ``wrench[side]``: the ground's wrench on the foot at the F/T sensor, sensor frame,
    ``(fx, fy, fz, tx, ty, tz)`` in N and N m; ``touching[side]``: its normal force is over
    the contact threshold; ``zmp_x``, ``zmp_y``: the measured ZMP (world, m; NaN when no foot
    carries load). The torso (the root body): ``roll``, ``pitch``, ``yaw`` and ``tilt`` (rad,
    the inclination sensor), ``gyro`` (rad/s, body frame), its position ``pelvis``
    (x, y, z in m) and linear velocity ``velocity`` (x, y, z in m/s, world). ``ankle[side]``:
    each ankle point's position (x, y, z in m, world), read once here for every controller
    and the recorder; ``time``: the simulation time of the reading (s)."""

    __slots__ = ("time", "wrench", "touching", "zmp_x", "zmp_y", "roll", "pitch", "yaw",
                 "tilt", "gyro", "pelvis", "velocity", "ankle")

    def __init__(self) -> None:
        zero = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self.time = 0.0
        self.wrench: dict[str, tuple[float, float, float, float, float, float]] = {
            s: zero for s in SIDES}
        self.touching: dict[str, bool] = {s: True for s in SIDES}
        self.zmp_x = self.zmp_y = math.nan
        self.roll = self.pitch = self.yaw = self.tilt = 0.0
        self.gyro: list[float] = [0.0, 0.0, 0.0]
        self.pelvis: list[float] = [0.0, 0.0, 0.0]
        self.velocity: list[float] = [0.0, 0.0, 0.0]
        self.ankle: dict[str, list[float]] = {s: [0.0, 0.0, 0.0] for s in SIDES}


class Sensors:
    """The simulated robot's sensors, resolved once from the MuJoCo model."""

    def __init__(self, mj, model: RobotModel, contact_force: float = CONTACT_FORCE) -> None:
        import mujoco

        def sensor(name: str) -> int:
            i = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SENSOR, name)
            if i < 0:
                raise SensorError(f"{model.path}: the model has no sensor {name!r}")
            return int(mj.sensor_adr[i])

        def site(name: str) -> int:
            i = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, name)
            if i < 0:
                raise SensorError(f"{model.path}: the model has no site {name!r}")
            return i

        self.contact_force = contact_force
        self.ft_force = {s: sensor(f"{s}_ft_force") for s in SIDES}
        self.ft_torque = {s: sensor(f"{s}_ft_torque") for s in SIDES}
        self.ft_site = {s: site(f"{s}_ft") for s in SIDES}
        self.gyro, self.accel = sensor("imu_gyro"), sensor("imu_accel")
        self.ankle_body = {s: int(mj.jnt_bodyid[mujoco.mj_name2id(
            mj, mujoco.mjtObj.mjOBJ_JOINT, LEG_JOINTS[s][5])]) for s in SIDES}
        self.sole_geoms = {s: frozenset(
            g for g in range(mj.ngeom)
            if descends(mj, int(mj.geom_bodyid[g]), self.ankle_body[s])
            and (mj.geom_contype[g] or mj.geom_conaffinity[g])) for s in SIDES}
        # the ground's geoms (the world body's: the floor, bumps and pit tiles), which a sole's
        # contact must be with to be the ground (not the other foot it brushes past)
        self.ground_geoms = frozenset(g for g in range(mj.ngeom) if int(mj.geom_bodyid[g]) == 0)
        # height of the sensor above the sole (the CoP plane), in the foot frame
        self.ft_depth = {s: float(model.legs[s].sole + mj.site_pos[self.ft_site[s]][2])
                         for s in SIDES}
        self.min_load = ZMP_LOAD_FRACTION * (9.81 * model.mass)
        self._feet = tuple((s, self.ft_force[s], self.ft_torque[s], self.ft_site[s],
                            self.ft_depth[s]) for s in SIDES)
        self._d = None                  # the MjData whose array views are kept (_bind)

    def wrench(self, d, side: Side) -> tuple[float, float, float, float, float, float]:
        """The ground's wrench on the foot at the F/T sensor, in the sensor frame
        (MuJoCo reports the leg's wrench on the foot: the opposite sign)."""
        sd = d.sensordata
        a, b = self.ft_force[side], self.ft_torque[side]
        return (-sd[a], -sd[a + 1], -sd[a + 2], -sd[b], -sd[b + 1], -sd[b + 2])

    def _bind(self, d) -> None:
        """Keep views of ``d``'s arrays: they share its memory for as long as it lives, and
        taking them anew costs more than the reading itself. Memoryviews of numpy's views:
        their ``tolist`` gives the same doubles as the array's, in two thirds of the time."""
        self._d = d
        mv = memoryview
        # memoryviews of float64 arrays: their tolist() gives floats (typeshed says int)
        self._sd: Any
        self._base: Any
        self._vel: Any
        self._sd, self._base, self._vel = mv(d.sensordata), mv(d.qpos[:7]), mv(d.qvel[:3])
        # each ankle body's position (3,), a view
        self._ankles: Any = tuple((s, mv(d.xpos[self.ankle_body[s]])) for s in SIDES)
        # each foot: side, force and torque addresses, its sensor site's rotation (9,) and
        # position (3,) (views), the sensor's depth above the sole
        self._bound = tuple((s, a, a + 1, a + 2, b, b + 1, b + 2, mv(d.site_xmat[sid]),
                             mv(d.site_xpos[sid]), dd) for s, a, b, sid, dd in self._feet)

    def read(self, d, r: Reading) -> Reading:
        """Fill ``r`` from the simulation state ``d`` (see the module doc for the ZMP)."""
        if d is not self._d:
            self._bind(d)
        r.time = d.time
        zx = zy = 0.0
        fz_total = 0.0
        # Python floats from here on: the arithmetic is the same IEEE double, 3x faster
        sd = self._sd.tolist()
        wrench, touching = r.wrench, r.touching
        contact, min_load = self.contact_force, self.min_load
        for s, a0, a1, a2, b0, b1, b2, site_R, site_p, dd in self._bound:
            fx, fy, fz, tx, ty = -sd[a0], -sd[a1], -sd[a2], -sd[b0], -sd[b1]
            wrench[s] = (fx, fy, fz, tx, ty, -sd[b2])
            touching[s] = fz > contact
            if fz > min_load:
                px, py = (-ty - fx * dd) / fz, (tx - fy * dd) / fz
                R0, R1, R2, R3, R4, R5, _, _, _ = site_R.tolist()
                sx, sy, _ = site_p.tolist()
                wx = sx + R0 * px + R1 * py - R2 * dd
                wy = sy + R3 * px + R4 * py - R5 * dd
                zx += wx * fz
                zy += wy * fz
                fz_total += fz
        if fz_total > 0.0:
            r.zmp_x = zx / fz_total
            r.zmp_y = zy / fz_total
        else:
            r.zmp_x = r.zmp_y = math.nan
        q = self._base.tolist()
        r.pelvis = q[:3]
        r.velocity = self._vel.tolist()
        ankle = r.ankle
        (s0, row0), (s1, row1) = self._ankles
        ankle[s0] = row0.tolist()
        ankle[s1] = row1.tolist()
        # rotations.quat_rpy(w, x, y, z) and quat_tilt(x, y), written out (the same
        # expressions, their integer 1 and 2 as the doubles they become; their clamps as the
        # builtins min and max decide them, NaN included)
        _, _, _, w, x, y, z = q
        r.roll = atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
        v = 2.0 * (w * y - z * x)
        v = v if v < 1.0 else 1.0
        r.pitch = asin(v if v > -1.0 else -1.0)
        r.yaw = atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        v = hypot(x, y)
        r.tilt = 2.0 * asin(v if v < 1.0 else 1.0)
        g = self.gyro
        r.gyro = sd[g:g + 3]
        return r

    def ground_height(self, d, side: Side, ankle_height: float) -> float:
        """The height of the ground a foot touches (m): the mean height of the sole's contact
        points (so a tilted foot does not read as a bump); the ankle point's height less the
        ankle's height above the sole when there is no contact."""
        geoms = self.sole_geoms[side]
        n = d.ncon
        c = d.contact                   # all contacts' fields as arrays, (ncon, ...)
        g1, g2, z = c.geom1[:n].tolist(), c.geom2[:n].tolist(), c.pos[:n, 2].tolist()
        zs = [z[i] for i in range(n) if g1[i] in geoms or g2[i] in geoms]
        if zs:
            return float(sum(zs) / len(zs))
        return float(d.xpos[self.ankle_body[side]][2]) - ankle_height

    def ground_found(self, d, side: Side, ankle_height: float) -> float:
        """The height of the ground a foot stands on (m), for ``ground_found``
        (:mod:`hubowalk.landing`): the highest of the sole's contact points with the ground
        (the world's geoms), where a flat sole rests (a sole across a box's edge stands on the
        box, as :func:`hubowalk.simscene.ground_under` sets the robot down; the mean of
        :meth:`ground_height` reads part of the way down to the floor there, and a foot
        tilted on the floor reads the floor either way). A contact with the robot itself (a
        swing sole brushing the other foot, 35 mm up) is not ground. With no such contact:
        the ankle point's height less the ankle's height above the sole."""
        geoms, ground = self.sole_geoms[side], self.ground_geoms
        n = d.ncon
        c = d.contact                   # all contacts' fields as arrays, (ncon, ...)
        g1, g2, z = c.geom1[:n].tolist(), c.geom2[:n].tolist(), c.pos[:n, 2].tolist()
        zs = [z[i] for i in range(n) if (g1[i] in geoms and g2[i] in ground)
              or (g2[i] in geoms and g1[i] in ground)]
        if zs:
            return float(max(zs))
        return float(d.xpos[self.ankle_body[side]][2]) - ankle_height

    def imu(self, d) -> np.ndarray:
        """(6,) gyro (rad/s) and accelerometer (m/s^2) of the torso IMU, a view."""
        return d.sensordata[self.gyro:self.gyro + 6] if self.accel == self.gyro + 3 else \
            np.concatenate([d.sensordata[self.gyro:self.gyro + 3],
                            d.sensordata[self.accel:self.accel + 3]])
