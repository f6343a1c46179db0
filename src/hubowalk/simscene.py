"""The simulated world: the robot's scene with terrain bumps and pits, and seeded courses.

A bump is a box standing on the floor. A pit cannot be cut into MuJoCo's infinite plane, so
when there are pits the plane is lowered below the deepest one and the ground at z = 0 is
rebuilt from boxes that tile the walking area around the pits (each pit gets its own box at
its bottom). The result is the same ground everywhere else: z = 0, same friction.
"""

from __future__ import annotations

import os

import numpy as np

from .terrain import GROUND_X, GROUND_Y, Bump

#: GROUND_X, GROUND_Y: the ground that is tiled when there are pits (m), the walking area
TILE_DEPTH = 0.5


def random_course(seed: int, length: float, roughness: float = 0.01, spacing: float = 0.6,
                  start: float = 0.4, lateral: float = 0.25) -> tuple[Bump, ...]:
    """A seeded random course along X: a bump or pit every ``spacing`` metres on average,
    heights uniform in ``[-roughness, roughness]`` (at least a quarter of it), from ``start``
    to ``length`` (and at least 2 m of it, so that marking time meets some too), each 0.2 to
    0.5 m long and 0.3 to 0.8 m wide, centred within ``lateral`` of the path."""
    rng = np.random.default_rng(seed)
    bumps = []
    x = start + rng.uniform(0.0, spacing)
    end = max(length, start + 2.0)
    while x < end:
        h = rng.uniform(0.25, 1.0) * roughness * rng.choice([-1.0, 1.0])
        bumps.append(Bump(x=float(x), y=float(rng.uniform(-lateral, lateral)), height=float(h),
                          length=float(rng.uniform(0.2, 0.5)),
                          width=float(rng.uniform(0.3, 0.8))))
        x += rng.uniform(0.5, 1.5) * spacing
    return tuple(bumps)


def _ground_tiles(pits: list[Bump]) -> list[tuple[float, float, float, float]]:
    """Rectangles (x0, x1, y0, y1) covering the ground area minus the pits."""
    xs = sorted({*GROUND_X, *[p.x - p.length / 2 for p in pits],
                 *[p.x + p.length / 2 for p in pits]})
    ys = sorted({*GROUND_Y, *[p.y - p.width / 2 for p in pits],
                 *[p.y + p.width / 2 for p in pits]})
    xs = [x for x in xs if GROUND_X[0] <= x <= GROUND_X[1]]
    ys = [y for y in ys if GROUND_Y[0] <= y <= GROUND_Y[1]]
    tiles = []
    for x0, x1 in zip(xs[:-1], xs[1:]):
        row = []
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
