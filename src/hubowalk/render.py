"""A video of a simulated run: MuJoCo's offscreen renderer, following the robot.

Needs an offscreen OpenGL: ``MUJOCO_GL=egl`` (Mesa's libEGL with its software rasteriser:
no display and no GPU needed) or ``MUJOCO_GL=osmesa`` (``apt install libosmesa6``).
:func:`render_run` sets ``egl`` when nothing was chosen and MuJoCo is not imported yet.
Writes ``.gif`` with Pillow and ``.mp4`` with imageio-ffmpeg (the ``plot`` extra).
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable

import numpy as np

from .errors import HubowalkError
from .rotations import rpy_quat_wxyz

VIDEO_FORMATS = (".mp4", ".gif", ".png")


class RenderError(HubowalkError):
    """The run cannot be rendered (no simulation in the file, no offscreen OpenGL, ...)."""


def _terrain(messages: list[dict]):
    from .terrain import Bump

    bumps = []
    for m in messages:
        for e in m.get("entities", []):
            for c in e.get("cubes", []):
                p, s = c["pose"]["position"], c["size"]
                h = s["z"] if p["z"] > 0 else -s["z"]
                bumps.append(Bump(x=p["x"], y=p["y"], length=s["x"], width=s["y"], height=h))
    return tuple(bumps)


def frame_count(duration: float, fps: float) -> int:
    """Frames of a video of ``duration`` seconds at ``fps``: one at 0 and one every 1/fps."""
    return int(math.floor(duration * fps + 1e-9)) + 1


def render_run(path: str, out: str, fps: float = 30.0, width: int = 640, height: int = 360,
               speed: float = 1.0, progress: Callable[[int, int], None] | None = None,
               at: float | None = None) -> int:
    """Render the run in MCAP ``path`` into ``out`` (.mp4 or .gif; .png: the one frame at
    time ``at``, default the middle of the run); returns the frame count."""
    if "mujoco" not in sys.modules:
        os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    from .mcaplog import read_metadata, read_topics
    from .model import RobotModel, builtin_path, builtin_scene
    from .simscene import build_scene
    from .tables import table

    ext = os.path.splitext(out)[1].lower()
    if ext not in VIDEO_FORMATS:
        raise RenderError(f"{out}: the video must be .mp4 or .gif (or .png for one frame)")
    directory = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(directory):
        raise RenderError(f"{out}: the directory {directory} does not exist")
    data = read_topics(path, ["/sim/pelvis", "/sim/joints", "/terrain"])
    if "/sim/pelvis" not in data or "/sim/joints" not in data:
        raise RenderError(f"{path}: not a simulation run (no /sim/pelvis and /sim/joints); "
                          "render the output of hubowalk simulate")
    meta = read_metadata(path).get("hubowalk", {})
    # the model as the file names it (khr3, or a model file's name), looked for as given and
    # then beside the log
    model = RobotModel.load(meta.get("model") or None, os.path.dirname(os.path.abspath(path)))
    scene_file = builtin_scene() if model.path == builtin_path() else model.path
    scene = build_scene(scene_file, _terrain(data["/terrain"].messages)
                        if "/terrain" in data else ())
    pel = table(data["/sim/pelvis"]).numeric()
    t = data["/sim/pelvis"].t
    joints = table(data["/sim/joints"]).numeric()
    qpos = np.zeros((len(t), scene.nq))
    qpos[:, :3] = np.column_stack([pel["x"], pel["y"], pel["z"]])
    qpos[:, 3:7] = rpy_quat_wxyz(pel["roll"], pel["pitch"], pel["yaw"])
    for i in range(1, scene.njnt):
        name = scene.joint(i).name
        key = f"position.{name}"
        if key in joints:
            qpos[:, scene.jnt_qposadr[i]] = joints[key]
    duration = float(t[-1] - t[0]) / speed
    n = frame_count(duration, fps)
    times = t[0] + np.arange(n) / fps * speed
    if ext == ".png":
        when = float(t[0] + 0.5 * (t[-1] - t[0])) if at is None else float(at)
        if not t[0] <= when <= t[-1]:
            raise RenderError(f"--at {when:g} s is outside the run ({t[0]:.2f} to {t[-1]:.2f} s)")
        times, n = np.array([when]), 1
    try:
        renderer = mujoco.Renderer(scene, height, width)
    except Exception as exc:  # no OpenGL context: say what to install
        raise RenderError(f"offscreen OpenGL is not available ({exc}); run with "
                          "MUJOCO_GL=egl (Mesa's libEGL) or MUJOCO_GL=osmesa "
                          "(apt install libosmesa6)") from None
    d = mujoco.MjData(scene)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.azimuth, cam.elevation = 2.6, 135.0, -15.0
    frames = []
    writer = None
    from .atomic import atomic_path

    if ext == ".mp4":
        try:
            import imageio_ffmpeg
        except ImportError:
            renderer.close()
            raise RenderError("writing .mp4 needs imageio-ffmpeg: pip install "
                              "'hubowalk[plot]' (or write a .gif)") from None
    try:
        with atomic_path(out, suffix=ext) as tmp:
            if ext == ".mp4":
                writer = imageio_ffmpeg.write_frames(tmp, (width, height), fps=fps, quality=7,
                                                     macro_block_size=1)
                writer.send(None)
            for f in range(n):
                k = min(int(np.searchsorted(t, times[f])), len(t) - 1)
                d.qpos[:] = qpos[k]
                mujoco.mj_forward(scene, d)
                cam.lookat[:] = (qpos[k, 0], qpos[k, 1], 0.55)
                renderer.update_scene(d, cam)
                img = renderer.render()
                if writer is not None:
                    writer.send(np.ascontiguousarray(img))
                else:
                    frames.append(img.copy())
                if progress is not None:
                    progress(f + 1, n)
            if writer is not None:
                writer.close()
                writer = None
            if ext in (".gif", ".png"):
                from PIL import Image

                images = [Image.fromarray(img) for img in frames]
            if ext == ".png":
                images[0].save(tmp, format="PNG")
            elif ext == ".gif":
                images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                               loop=0, duration=int(round(1000 / fps)))
    finally:
        if writer is not None:
            writer.close()
        renderer.close()
    return n
