"""The simulated world: the robot's scene with terrain bumps and pits, and seeded courses.

A bump is a box standing on the floor. A pit cannot be cut into MuJoCo's infinite plane, so
when there are pits the plane is lowered below the deepest one and the ground at z = 0 is
rebuilt from boxes that tile the walking area around the pits (each pit gets its own box at
its bottom). The result is the same ground everywhere else: z = 0, same friction.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from .gait import GaitConfig, build
from .plan import Plan
from .terrain import GROUND_X, GROUND_Y, Bump

#: GROUND_X, GROUND_Y: the ground that is tiled when there are pits (m), the walking area
TILE_DEPTH = 0.5


#: the built-in KHR-3's sole about its ankle point (m): ahead, behind, width (models/README.md)
SOLE_FRONT, SOLE_BACK, SOLE_WIDTH = 0.153, 0.081, 0.14


@dataclass(frozen=True)
class Foothold:
    """Where a foot stands (its ankle point, world x, y and heading, m and rad) and, for a
    landing, where it lifted off (``None`` for a foot standing there from the start)."""

    x: float
    y: float
    yaw: float
    from_x: float | None = None
    from_y: float | None = None


def footholds(plan: Plan, config: GaitConfig | None = None) -> tuple[Foothold, ...]:
    """The plan's footholds as the gait generator lays them: the two starting feet, then
    every landing with the point its foot lifted from (the swing path)."""
    cfg = config or GaitConfig.from_plan(plan)
    half = 0.5 * cfg.foot_spacing
    out = [Foothold(0.0, half, 0.0), Foothold(0.0, -half, 0.0)]
    where = {"left": (0.0, half), "right": (0.0, -half)}
    for rec in build(plan.steps, cfg).records:
        x0, y0 = where[rec.swing]
        x, y, yaw = rec.landing
        out.append(Foothold(float(x), float(y), float(yaw), float(x0), float(y0)))
        where[rec.swing] = (float(x), float(y))
    return tuple(out)


def _sole_box(f: Foothold, front: float, back: float, width: float
              ) -> tuple[float, float, float, float]:
    """Axis-aligned box (x0, x1, y0, y1) around a sole at a foothold (any heading)."""
    c, s_ = math.cos(f.yaw), math.sin(f.yaw)
    xs, ys = [], []
    for a in (-back, front):
        for b in (-0.5 * width, 0.5 * width):
            xs.append(f.x + c * a - s_ * b)
            ys.append(f.y + s_ * a + c * b)
    return min(xs), max(xs), min(ys), max(ys)


def _overlaps(box, others, margin: float) -> bool:
    x0, x1, y0, y1 = box
    return any(x0 < b[1] + margin and b[0] < x1 + margin and y0 < b[3] + margin
               and b[2] < y1 + margin for b in others)


def _feature(rng: np.random.Generator, f: Foothold, front: float, back: float, width: float,
             h: float) -> tuple[tuple[float, float, float, float], float]:
    """One box at a landing (see :func:`random_course`): (x0, x1, y0, y1) and its height."""
    sx0, sx1, sy0, sy1 = _sole_box(f, front, back, width)
    kind = int(rng.integers(0, 3))       # 0 whole sole, 1 part of it, 2 across the swing path
    if kind == 0:
        m = rng.uniform(0.02, 0.08, size=4)
        return (float(sx0 - m[0]), float(sx1 + m[1]), float(sy0 - m[2]), float(sy1 + m[3])), h
    if kind == 1:
        edge = int(rng.integers(0, 4))   # the box comes in from the toe (+x), heel, left, right
        frac = float(rng.uniform(0.2, 0.8))
        reach = float(rng.uniform(0.05, 0.2))
        m = rng.uniform(0.02, 0.08, size=2)
        if edge < 2:
            cut = sx1 - frac * (sx1 - sx0) if edge == 0 else sx0 + frac * (sx1 - sx0)
            xs = (cut, sx1 + reach) if edge == 0 else (sx0 - reach, cut)
            return (float(xs[0]), float(xs[1]), float(sy0 - m[0]), float(sy1 + m[1])), h
        cut = sy1 - frac * (sy1 - sy0) if edge == 2 else sy0 + frac * (sy1 - sy0)
        ys = (cut, sy1 + reach) if edge == 2 else (sy0 - reach, cut)
        return (float(sx0 - m[0]), float(sx1 + m[1]), float(ys[0]), float(ys[1])), h
    # halfway along the swing, under the middle of the sole's path: a bump (trip hazard)
    c, s_ = math.cos(f.yaw), math.sin(f.yaw)
    x0 = f.x if f.from_x is None else f.from_x          # where the swing began
    y0 = f.y if f.from_y is None else f.from_y
    mx = 0.5 * (x0 + f.x) + c * 0.5 * (front - back)
    my = 0.5 * (y0 + f.y) + s_ * 0.5 * (front - back)
    along, across = float(rng.uniform(0.04, 0.12)), float(rng.uniform(0.1, 0.25))
    if abs(f.y - y0) > abs(f.x - x0):     # a side step: it lies across y
        along, across = across, along
    return (float(mx - 0.5 * along), float(mx + 0.5 * along), float(my - 0.5 * across),
            float(my + 0.5 * across)), abs(h)


def random_course(seed: int, where: "float | tuple[Foothold, ...]", roughness: float = 0.01,
                  spacing: float = 0.6, start: float = 0.4, lateral: float = 0.25,
                  sole: tuple[float, float, float] = (SOLE_FRONT, SOLE_BACK, SOLE_WIDTH),
                  ) -> tuple[Bump, ...]:
    """A seeded random course: a deterministic function of ``seed``, ``where`` and
    ``roughness``. Heights are uniform in ``[roughness/4, roughness]``, bumps or pits alike.

    ``where`` the plan's :func:`footholds`: the course follows the walk wherever it goes
    (marking time, side steps, turns, backward, however long). Three landings in four get a
    box, with equal odds under the whole sole (2-8 cm beyond its edges), under part of the
    sole (its edge crosses the sole 20-80 % of the way from the toe, the heel or one side),
    or a short bump across the swing path halfway between lift-off and landing (a trip
    hazard). Boxes never overlap (1 cm apart at least; up to four draws find one that fits).
    A landing on the foot's starting place (marking time) puts the box under the robot's
    starting feet too: the simulator stands the robot on it.

    ``where`` a length (m, the old course): boxes along +X from ``start``, one every
    ``spacing`` on average, 0.2-0.5 m long, 0.3-0.8 m wide, within ``lateral`` of y = 0.
    """
    rng = np.random.default_rng(seed)
    bumps: list[Bump] = []

    def height() -> float:
        return float(rng.uniform(0.25, 1.0) * roughness * rng.choice([-1.0, 1.0]))

    if not isinstance(where, tuple):
        x = start + rng.uniform(0.0, spacing)
        end = max(float(where), start + 2.0)
        while x < end:
            h = height()
            bumps.append(Bump(x=float(x), y=float(rng.uniform(-lateral, lateral)), height=h,
                              length=float(rng.uniform(0.2, 0.5)),
                              width=float(rng.uniform(0.3, 0.8))))
            x += rng.uniform(0.5, 1.5) * spacing
        return tuple(bumps)

    front, back, width = sole
    boxes: list[tuple[float, float, float, float]] = []
    for f in where:
        if f.from_x is None:
            continue
        if rng.uniform() < 0.25:          # a quarter of the landings on flat ground
            continue
        for _ in range(4):                # what fits among the boxes laid so far
            box, h = _feature(rng, f, front, back, width, height())
            if not _overlaps(box, boxes, 0.01):
                boxes.append(box)
                x0, x1, y0, y1 = box
                bumps.append(Bump(x=0.5 * (x0 + x1), y=0.5 * (y0 + y1), height=h,
                                  length=x1 - x0, width=y1 - y0))
                break
    return tuple(bumps)


def ground_under(bumps: tuple[Bump, ...], x: float, y: float, yaw: float,
                 sole: tuple[float, float, float] = (SOLE_FRONT, SOLE_BACK, SOLE_WIDTH),
                 n: int = 9) -> float:
    """The height a flat sole at ankle pose ``(x, y, yaw)`` rests on (m, 0 for the floor):
    the highest bump under any part of it; else the floor, unless the whole sole is over
    pits (then the shallowest pit bottom under it). Sampled on an ``n`` x ``n`` grid."""
    front, back, width = sole
    a = np.linspace(-back, front, n)
    b = np.linspace(-0.5 * width, 0.5 * width, n)
    A, B = np.meshgrid(a, b)
    c, s_ = math.cos(yaw), math.sin(yaw)
    px, py = (x + c * A - s_ * B).ravel(), (y + s_ * A + c * B).ravel()   # (n*n,)
    ground = np.zeros(px.shape)
    top = np.full(px.shape, -np.inf)
    for bump in bumps:
        inside = (np.abs(px - bump.x) < 0.5 * bump.length) & \
            (np.abs(py - bump.y) < 0.5 * bump.width)
        if bump.height > 0:
            top = np.where(inside, np.maximum(top, bump.height), top)
        else:
            ground = np.where(inside, np.minimum(ground, bump.height), ground)
    if np.isfinite(top).any():
        return float(top.max())
    return float(ground.max())


def _ground_tiles(pits: list[Bump]) -> list[tuple[float, float, float, float]]:
    """Rectangles (x0, x1, y0, y1) covering the ground area minus the pits."""
    xs = sorted({*GROUND_X, *[p.x - p.length / 2 for p in pits],
                 *[p.x + p.length / 2 for p in pits]})
    ys = sorted({*GROUND_Y, *[p.y - p.width / 2 for p in pits],
                 *[p.y + p.width / 2 for p in pits]})
    xs = [x for x in xs if GROUND_X[0] <= x <= GROUND_X[1]]
    ys = [y for y in ys if GROUND_Y[0] <= y <= GROUND_Y[1]]
    tiles: list[tuple[float, float, float, float]] = []
    for x0, x1 in zip(xs[:-1], xs[1:]):
        row: list[float] = []          # the y range of the tile being grown
        for y0, y1 in zip(ys[:-1], ys[1:]):
            cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            in_pit = any(abs(cx - p.x) < p.length / 2 and abs(cy - p.y) < p.width / 2
                         for p in pits)
            if in_pit:
                if row:
                    tiles.append((x0, x1, row[0], row[1]))
                    row = []
            else:
                row = [row[0], y1] if row else [y0, y1]
        if row:
            tiles.append((x0, x1, row[0], row[1]))
    return tiles


def build_scene(scene_path: str, bumps: tuple[Bump, ...] = ()):
    """Compile the scene at ``scene_path`` with ``bumps`` (MuJoCo model)."""
    import mujoco

    spec = mujoco.MjSpec.from_file(os.fspath(scene_path))
    floor = spec.geom("floor")
    if floor is None:
        planes = [g for g in spec.worldbody.geoms if g.type == mujoco.mjtGeom.mjGEOM_PLANE]
        floor = planes[0] if planes else None
    if floor is None:  # a robot file without ground: hubowalk's built-in floor
        floor = spec.worldbody.add_geom()
        floor.name = "floor"
        floor.type = mujoco.mjtGeom.mjGEOM_PLANE
        floor.size = [0.0, 0.0, 0.05]
        floor.friction = [1.0, 0.02, 0.001]
        floor.condim = 3
        floor.rgba = [0.2, 0.3, 0.4, 1.0]
        light = spec.worldbody.add_light()
        light.pos = [0.0, 0.0, 3.5]
        light.dir = [0.0, 0.0, -1.0]
    friction = list(floor.friction) if floor is not None else [1.0, 0.02, 0.001]
    mat = floor.material if floor is not None else ""
    pits = [b for b in bumps if b.height < 0]

    def box(name, x0, x1, y0, y1, z0, z1, rgba=None):
        g = spec.worldbody.add_geom()
        g.name = name
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.size = [0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.5 * (z1 - z0)]
        g.pos = [0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1)]
        g.friction = friction
        g.condim = 3
        if rgba is not None:
            g.rgba = rgba
        elif mat:
            g.material = mat
        return g

    if pits:
        deepest = min(p.height for p in pits)
        if floor is not None:
            floor.pos = [0.0, 0.0, deepest - TILE_DEPTH]
        for i, (x0, x1, y0, y1) in enumerate(_ground_tiles(pits)):
            box(f"ground{i}", x0, x1, y0, y1, -TILE_DEPTH, 0.0)
        for i, p in enumerate(pits):
            box(f"pit{i}", p.x - p.length / 2, p.x + p.length / 2, p.y - p.width / 2,
                p.y + p.width / 2, deepest - TILE_DEPTH, p.height, rgba=[0.5, 0.3, 0.2, 1])
    for i, b in enumerate(x for x in bumps if x.height > 0):
        box(f"bump{i}", b.x - b.length / 2, b.x + b.length / 2, b.y - b.width / 2,
            b.y + b.width / 2, 0.0, b.height, rgba=[0.6, 0.5, 0.3, 1])
    return spec.compile()
