"""The ``hubowalk`` command line: a thin layer over the library.

Exit status: 0 success; 1 the command ran and its verdict is negative (a continuity
violation, a fall); 2 bad usage or bad input. Errors of input are raised as click exceptions
here, at the edge, and never as tracebacks.
"""

from __future__ import annotations

import contextlib
import csv
import math
import os
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

import click
import numpy as np
from rich.console import Console
from rich.markup import escape
from rich.table import Table as RichTable

from . import __version__
from .controllers import CONTROLLERS, OPT_IN
from .errors import HubowalkError

if TYPE_CHECKING:
    from rich.progress import Progress

    from .sweep import Reporter

console = Console(highlight=False, width=max(100, Console().width))
err_console = Console(stderr=True, highlight=False)


class InputError(click.ClickException):
    """Bad input: a one-line message on stderr and exit status 2."""

    exit_code = 2


class Verdict(click.ClickException):
    """The command ran and its verdict is negative: exit status 1."""

    exit_code = 1


def _input_error(exc: HubowalkError) -> InputError:
    return InputError(str(exc))


def _blame(exc: HubowalkError, plan_file: str, *named: str) -> InputError:
    """The error's message, naming the plan unless it names its own culprit (the model file,
    the output, an option)."""
    from .model import ModelError

    text = str(exc)
    if isinstance(exc, ModelError) or text.startswith((plan_file, "--", *named)):
        return InputError(text)
    return InputError(f"{plan_file}: {text}")


def _check_output(path: str, option: str = "-o") -> None:
    """Refuse, before any work, an output path that cannot be written: empty, a directory,
    in a directory that does not exist or that this user cannot write."""
    if not path or not path.strip():
        raise InputError(f"{option} {path!r}: the output path is empty")
    if os.path.isdir(path):
        raise InputError(f"{path}: is a directory (give a file name)")
    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise InputError(f"{path}: the directory {directory} does not exist")
    if not os.access(directory, os.W_OK | os.X_OK):
        raise InputError(f"{path}: cannot write in {directory} (permission denied)")


def _check_size(job: str, output: str | None, samples: float) -> None:
    from .limits import check

    check(job, samples, output)  # LimitError: a HubowalkError, exit 2 at the caller


@contextlib.contextmanager
def _reading(path: str):
    """Turn any failure of a reader on a damaged file into exit 2 naming the file. The
    library's own errors (HubowalkError) and click's pass through unchanged. A path that is
    not a regular file (/dev/zero, a pipe: a read that may never end) is refused first."""
    import stat

    try:
        mode = os.stat(path).st_mode
    except OSError:
        mode = None  # missing or unreadable: the reader says which
    if mode is not None and not stat.S_ISREG(mode) and not stat.S_ISDIR(mode):
        raise InputError(f"{path}: not a regular file")
    try:
        yield
    except (HubowalkError, click.ClickException):
        raise
    except OSError as exc:
        if exc.filename is not None and os.path.abspath(os.fsdecode(exc.filename)) != \
                os.path.abspath(path):
            raise  # writing an output, not reading the input: the caller names it
        raise InputError(f"{path}: cannot read it: {exc.strerror or exc}") from None
    except Exception as exc:  # the mcap reader, zstd, lz4, json on a damaged file
        text = str(exc).strip().splitlines()
        raise InputError(f"{path}: not a readable hubowalk file ({type(exc).__name__}"
                         f"{': ' + text[0][:200] if text else ''})") from None


@contextlib.contextmanager
def _exclusive(output: str):
    """Hold a lock on OUTPUT while a run writes it: a second run on the same path is
    refused (exit 2) instead of silently overwriting the first's file. The lock is an
    advisory flock on a hidden file next to OUTPUT, removed when the run ends (one that a
    killed run leaves is not held, and the next run takes it over)."""
    try:
        import fcntl
    except ImportError:  # no flock (Windows): no lock
        yield
        return
    directory = os.path.dirname(os.path.abspath(output))
    lock = os.path.join(directory, f".{os.path.basename(output)}.lock")
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise InputError(f"{output}: cannot write in {directory}: {exc.strerror}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise InputError(f"{output}: another hubowalk run is writing this file; wait for "
                             "it or choose another name") from None
        try:
            same = os.stat(lock).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the previous holder removed it between our open and our lock
    try:
        yield
    finally:
        try:
            os.unlink(lock)
        except OSError:
            pass
        os.close(fd)


def _stage(text: str):
    """A spinner with what a long job is doing, on a terminal (nothing otherwise)."""
    if not err_console.is_terminal:
        return contextlib.nullcontext()
    return err_console.status(text)


@contextlib.contextmanager
def _count_bar(text: str, total: int | None):
    """A progress bar over ``total`` things (None: told later) on a terminal; yields
    ``tell(done, total=None)`` (a no-op elsewhere)."""
    if not err_console.is_terminal or (total is not None and total <= 0):
        yield lambda done, total=None: None
        return
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    with Progress(TextColumn(text), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=err_console, transient=True) as bar:
        task = bar.add_task(text, total=total)

        def tell(done: int, total: int | None = None) -> None:
            if total is None:
                bar.update(task, completed=done)
            else:
                bar.update(task, completed=done, total=total)

        yield tell


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="hubowalk")
def main() -> None:
    """Plan, simulate and inspect biped walking the way KHR-3 (HUBO) walked.

    hubowalk implements Park, Kim, Lee and Oh, "Online Free Walking Trajectory Generation for
    Biped Humanoid Robot KHR-3 (HUBO)": cycloid swing-ankle trajectories and 3rd-order
    polynomial pelvis trajectories, continuous while period, stride and double support change
    from step to step.

    \b
    Exit status: 0 success; 1 a negative verdict (a continuity violation);
    2 bad usage or bad input.
    """


# ---------------------------------------------------------------------- plan

RATE = click.FloatRange(1.0, 100000.0)


MODEL_HELP = "The robot: 'khr3' (built in) or a path to an MJCF file (default: the plan's)."


def _load_model(spec: str | None, plan_path: str | None = None):
    from .model import RobotModel

    base = os.path.dirname(os.path.abspath(plan_path)) if plan_path else None
    return RobotModel.load(spec, base)


@main.command("plan")
@click.argument("plan_file", metavar="PLAN.yaml", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "output", required=True, metavar="OUT.mcap",
              type=click.Path(dir_okay=False), help="The MCAP file to write.")
@click.option("--rate", type=RATE, metavar="HZ", default=None,
              help="Samples per second (default: the plan's rate, else 100).")
@click.option("--model", "model_spec", metavar="PATH", default=None, help=MODEL_HELP)
@click.option("--tf-rate", type=RATE, metavar="HZ", default=100.0, show_default=True,
              help="Samples per second of /tf, the robot's frames for viewing (at most the "
                   "plan's rate).")
def plan_cmd(plan_file: str, output: str, rate: float | None, model_spec: str | None,
             tf_rate: float) -> None:
    """Generate the trajectories of a step plan and write them to MCAP.

    Reads the YAML step plan PLAN.yaml, generates the pelvis and ankle trajectories of the
    paper (swing ankle: cycloid, eq. 1; pelvis: cubics, eqs. 2 and 4), turns them into joint
    angles with the closed-form leg kinematics of the robot, and computes the ZMP of the
    whole-body motion (the multibody dynamics of every link). Writes /plan/pelvis,
    /plan/ankle/left, /plan/ankle/right, /plan/steps, /plan/joints, /plan/zmp, and /tf,
    /robot_description and /scene for Foxglove's 3D panel (/tf at --tf-rate). Prints a
    summary: steps, duration, distance, mean speed, and the ZMP margin to the support
    polygon of every step (negative: outside), with a warning when the plan is dynamically
    infeasible.

    A pose out of a leg's reach or past a joint limit is refused (exit 2), naming the step,
    the time and by how much. OUT.mcap is written completely or not at all: an existing file
    is replaced only when the new one is finished.
    """
    from .gait import generate
    from .joints import gait_config, plan_joints
    from .mcaplog import FAST_COMPRESSION, LogWriter
    from .plan import load_plan
    from .planlog import attach_plan_source, pelvis_reversal, plan_metadata, summary, write_plan
    from .zmp import support_margins

    _check_output(output)
    click.get_current_context().with_resource(_exclusive(output))
    try:
        plan = load_plan(plan_file)
        model = _load_model(model_spec or plan.model, plan_file)
        rate = rate or plan.rate
        samples = plan.duration * rate + 1
        _check_size("plan", output, samples)
        with _stage(f"generating {samples:,.0f} samples"):
            traj = generate(plan, rate=rate, config=gait_config(plan, model))
        try:
            with _stage(f"solving the legs' joints at {len(traj.t):,} samples"):
                joints = plan_joints(model, traj)
        except HubowalkError as exc:
            raise InputError(f"{plan_file}: {exc}") from None
        zmp = _zmp_with_progress(model, traj, joints)
        margin, phases = support_margins(model, traj, zmp)
        with _stage(f"writing {output}"), \
                LogWriter(output, compression_level=FAST_COMPRESSION) as log:
            log.metadata("hubowalk", plan_metadata(plan, rate, model.path))
            attach_plan_source(log, plan)
            write_plan(log, model, traj, joints, zmp, margin, tf_rate)
    except HubowalkError as exc:
        raise _blame(exc, plan_file, output) from None
    s = summary(traj)
    table = RichTable(title=f"{plan.name or os.path.basename(plan_file)} -> {output}",
                      show_header=False, box=None, title_justify="left")
    table.add_row("steps", f"{int(s['steps'])}")
    table.add_row("duration", f"{s['duration']:.3f} s ({len(traj.t)} samples at {rate:g} Hz)")
    table.add_row("distance", f"{s['distance']:.3f} m")
    table.add_row("mean speed", f"{s['speed']:.3f} m/s ({s['speed_kmh']:.2f} km/h)")
    table.add_row("ZMP margin", f"{margin.min() * 1000:+.1f} mm at worst "
                                "(distance inside the support polygon)")
    console.print(table)
    _print_margins(phases)
    _warn_sway(plan)
    back = pelvis_reversal(traj)
    if back > 1e-3:
        err_console.print(f"warning: the pelvis moves backward by {back * 1000:.1f} mm in this "
                          "forward walk: alpha or beta is too large for its period")
    outside = [p for p in phases if p.margin < 0]
    if outside:
        worst = min(outside, key=lambda p: p.margin)
        err_console.print(
            f"warning: dynamically infeasible as planned: the ZMP leaves the support polygon "
            f"in {len(outside)} of {len(phases)} phases (worst {worst.margin * 1000:+.1f} mm, "
            f"{worst.phase} at t = {worst.time:.2f} s); on the robot the controllers must "
            "make up for it")


def _zmp_with_progress(model, traj, joints, chunk: int = 2000):
    """The planned ZMP (N, 2), with a bar on a terminal: computed in slices of ``chunk``
    samples, which gives the same numbers as in one go (each sample's ZMP is its own)."""
    import dataclasses

    from .zmp import plan_zmp

    n = len(traj.t)
    if not err_console.is_terminal or n <= chunk:
        return plan_zmp(model, traj, joints)
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    parts = []
    with Progress(TextColumn("ZMP"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("samples"), TimeRemainingColumn(), console=err_console,
                  transient=True) as bar:
        task = bar.add_task("zmp", total=n)
        for a in range(0, n, chunk):
            b = min(n, a + chunk)
            part = dataclasses.replace(traj, t=traj.t[a:b], pos=traj.pos[a:b],
                                       vel=traj.vel[a:b])
            jpart = dataclasses.replace(joints, t=joints.t[a:b], q=joints.q[a:b],
                                        root_pos=joints.root_pos[a:b],
                                        root_quat=joints.root_quat[a:b])
            parts.append(plan_zmp(model, part, jpart))
            bar.update(task, completed=b)
    return np.concatenate(parts)


def _warn_sway(plan) -> None:
    from .plan import sway_warnings

    for line in sway_warnings(plan):
        err_console.print(f"warning: {line}")


def _print_margins(phases, limit: int = 40) -> None:
    shown = phases if len(phases) <= limit else sorted(phases, key=lambda p: p.margin)[:10]
    table = RichTable(title="ZMP margin per phase" + ("" if len(phases) <= limit else
                                                      " (the 10 worst)"),
                      title_justify="left", box=None)
    table.add_column("phase")
    table.add_column("margin (mm)", justify="right")
    table.add_column("at (s)", justify="right")
    for p in shown:
        style = "red" if p.margin < 0 else ""
        table.add_row(p.phase, f"[{style}]{p.margin * 1000:+.1f}[/]" if style else
                      f"{p.margin * 1000:+.1f}", f"{p.time:.2f}")
    console.print(table)


# ---------------------------------------------------------------------- simulate

@main.command("simulate")
@click.argument("plan_file", metavar="PLAN.yaml", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "output", required=True, metavar="OUT.mcap",
              type=click.Path(dir_okay=False), help="The MCAP file to write.")
@click.option("--bump", "bumps", multiple=True, metavar="SPEC",
              help="A bump or pit: x=..,height=..[,y=..][,length=..][,width=..] in metres "
                   "(negative height: a pit). Repeatable; adds to the plan's terrain:.")
@click.option("--disable", "disabled", multiple=True, metavar="CONTROLLER",
              type=click.Choice(list(CONTROLLERS)),
              help="Switch a controller off (repeatable).")
@click.option("--enable", "enabled", multiple=True, metavar="CONTROLLER",
              type=click.Choice(list(OPT_IN)),
              help="Switch an opt-in controller on (repeatable): step_placement, capture "
                   "point stepping; load_transfer, a hold's soft landing that stops under "
                   "the weight; velocity_feedforward, the servos' lag taken out of the "
                   "planned motion; swing_height, swing_level, the swing foot's height and "
                   "level (README, Simulation); none was measured to lower the fall rate.")
@click.option("--seed", type=click.IntRange(0, 2**63 - 1), default=None, metavar="N",
              help="Add a random course of bumps and pits, seeded by N.")
@click.option("--roughness", type=click.FloatRange(0.0, 0.2), default=0.005, show_default=True,
              metavar="M", help="Largest bump or pit of the random course (m).")
@click.option("--model", "model_spec", metavar="PATH", default=None, help=MODEL_HELP)
@click.option("--control-period", type=click.FloatRange(0.0005, 0.1), default=0.01,
              show_default=True, metavar="S", help="Period of the walking control (s).")
@click.option("--physics-step", type=click.FloatRange(0.0001, 0.01), default=0.001,
              show_default=True, metavar="S", help="MuJoCo time step (s).")
@click.option("--settle", type=click.FloatRange(0.0, 60.0), default=1.0, show_default=True,
              metavar="S", help="Time to stand after the plan ends (the ZMP controller's).")
def simulate_cmd(plan_file: str, output: str, bumps, disabled, enabled, seed, roughness,
                 model_spec, control_period, physics_step, settle) -> None:
    """Walk a step plan closed-loop in MuJoCo, with the paper's controllers, and log it.

    The online generator drives the robot every control period (10 ms, the HUBO walking
    control period) over physics stepped every millisecond; the leg joints follow through
    their position servos. The paper's controllers modify the references (Fig. 7, 12):

    \b
      damping              ankle roll and pitch, support phase, recovered in swing
      landing_orientation  ankle compliance for a short time after touch-down (eq. 7)
      landing_timing       at the end of a swing without contact, hold the schedule
                           and keep reaching down (event "A" of Fig. 17)
      zmp                  pelvis, centring the ZMP in double support at the stop

    Beyond the paper, on by default: torso_attitude (the loaded ankles against the torso's
    lean), support (the pelvis against the DCM error toward the side a sole that pivots on
    an edge hangs over), dcm (the pelvis against the DCM error), compliance (the load
    feed-forward) and ground_found (a landed foot stands on the millimetres of terrain under
    it, read at its highest contact with the ground); on with --enable: step_placement
    (capture point stepping), load_transfer (a landing hold's soft landing that stops
    lowering a foot that carries the weight), velocity_feedforward (the servos' 20 ms lag
    taken out of the planned motion), swing_height (the swing ankle raised by its measured
    lag behind its reference) and swing_level (the airborne sole turned level); none was
    measured to lower the fall rate (README, Simulation).

    Writes the /sim/* topics (pelvis, ankles, joints, commands, F/T, ZMP, IMU, controllers,
    events), the references as executed under /plan/*, and /tf, /robot_description, /scene
    and /terrain for Foxglove. Prints a summary: distance, steps, landing holds, largest
    tilt, ZMP margin, fell or not.

    Exit status 1 when the robot falls (the file holds everything up to the fall). Ctrl-C
    ends the run and writes what was simulated.
    """
    from .gait import generate
    from .joints import gait_config, plan_joints
    from .plan import load_plan
    from .simlog import SimStream
    from .simulate import SimOptions, Simulator
    from .terrain import MIN_BUMP_SIZE, BumpError, parse_bump_spec

    _check_output(output)
    click.get_current_context().with_resource(_exclusive(output))
    if seed is not None and roughness < 4 * MIN_BUMP_SIZE:
        raise InputError(f"--roughness {roughness:g}: with --seed the random course needs a "
                         f"roughness of at least {4 * MIN_BUMP_SIZE:g} m (or leave out --seed "
                         "for flat ground)")
    try:
        plan = load_plan(plan_file)
        from .plan import MAX_TERRAIN

        if len(bumps) + len(plan.terrain) > MAX_TERRAIN:
            raise InputError(f"--bump: {len(bumps)} bumps and pits (and {len(plan.terrain)} in "
                             f"the plan); at most {MAX_TERRAIN} in all")
        parsed = []
        for spec in bumps:
            try:
                parsed.append(parse_bump_spec(spec))
            except BumpError as exc:
                raise InputError(f"--bump {spec!r}: {exc}") from None
        try:
            options = SimOptions(control_period=control_period, physics_step=physics_step,
                                 disable=frozenset(disabled), enable=frozenset(enabled),
                                 bumps=tuple(parsed), seed=seed,
                                 roughness=roughness, settle=settle)
        except HubowalkError as exc:
            raise InputError(f"--control-period {control_period:g}, --physics-step "
                             f"{physics_step:g}: {exc}") from None
        model = _load_model(model_spec or plan.model, plan_file)
        model.check_simulation()
        _check_size("simulate", output, (plan.duration + settle) / control_period)
        _check_size("check", None, plan.duration * plan.rate + 1)
        # refuse an unreachable plan before simulating it, as `plan` does
        traj = generate(plan, config=gait_config(plan, model))
        plan_joints(model, traj)
        _refuse_bumps_under_the_feet(plan_file, plan, bumps, parsed, model, traj)
        try:
            sim = Simulator(plan, model, options)
        except BumpError as exc:
            raise InputError(f"--seed {seed}: the random course: {exc}") from None
        stream = SimStream(output)
    except HubowalkError as exc:
        raise _blame(exc, plan_file, output) from None

    total = plan.duration + settle
    result = None
    with _Interrupts() as interrupts:        # Ctrl-C and SIGTERM end the run, never a write
        try:
            result = _run_with_progress(
                sim, total, on_chunk=lambda so_far, a, b: interrupts.shielded(
                    stream.append, so_far, a, b))
        except KeyboardInterrupt:            # before the loop began: nothing was simulated
            stream.close(keep=False)
            err_console.print("interrupted; nothing written")
            sys.exit(130)
        except BaseException:
            stream.close(keep=False)
            raise
        interrupts.shielded(stream.close, result, reraise=False)
    from .zmp import planned_margins

    planned = None
    if not result.interrupted:    # Ctrl-C ends the command now, not after the whole plan's
        try:      # the plan's own margins, on a 2 ms grid of its pieces, beside the measured
            planned = planned_margins(plan, model, resolution=0.002)
        except HubowalkError:
            pass
    _print_sim_summary(result, output, planned)
    _warn_sway(plan)
    if result.interrupted:
        err_console.print(f"interrupted at t = {result.sim_time:.2f} s; {output} holds the run "
                          "so far")
        sys.exit(130)
    if result.fell:
        fall = next(e for e in result.events if e.kind == "fall")
        raise Verdict(f"the robot fell at t = {fall.t:.2f} s ({fall.detail}); {output} holds "
                      "the run up to the fall")


def _refuse_bumps_under_the_feet(plan_file, plan, specs, parsed, model, traj) -> None:
    """A bump or pit where a foot stands at the start: refused, naming where it came from."""
    from .gait import LEFT, RIGHT
    from .terrain import under_the_feet

    feet = {}
    for side, base in (("left", LEFT), ("right", RIGHT)):
        x, y, yaw = traj.pos[0, base], traj.pos[0, base + 1], traj.pos[0, base + 3]
        c, s_ = math.cos(yaw), math.sin(yaw)
        poly = model.sole_polygon(side)                      # (M, 2) ankle frame
        feet[side] = np.column_stack([x + c * poly[:, 0] - s_ * poly[:, 1],
                                      y + s_ * poly[:, 0] + c * poly[:, 1]])
    named = [(f"{plan_file}: terrain[{i}]", b) for i, b in enumerate(plan.terrain)]
    named += [(f"--bump {spec!r}", b) for spec, b in zip(specs, parsed)]
    for where, bump in named:
        under = under_the_feet(bump, feet)
        if under is not None:
            kind = "bump" if bump.height > 0 else "pit"
            x0, x1 = feet[under][:, 0].min(), feet[under][:, 0].max()
            raise InputError(f"{where}: the {kind} lies under the {under} foot at the start "
                             f"(the sole spans x {x0:+.3f} to {x1:+.3f} m); the robot must "
                             "start on flat ground")


class _Interrupts:
    """Within the block, SIGINT and SIGTERM raise KeyboardInterrupt (the run ends with what
    was simulated), except inside :meth:`shielded`, which finishes first: a signal never
    leaves half a chunk in a file."""

    def __init__(self) -> None:
        self.depth = 0
        self.pending = False

    def _handler(self, signum, frame) -> None:
        if self.depth:
            self.pending = True
        else:
            raise KeyboardInterrupt

    def __enter__(self) -> "_Interrupts":
        import signal

        self._old = {sig: signal.signal(sig, self._handler)
                     for sig in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *exc) -> None:
        import signal

        for sig, old in self._old.items():
            signal.signal(sig, old)

    def shielded(self, fn, *args, reraise: bool = True):
        """``fn(*args)``, a signal meanwhile raised when it returns (``reraise``) or
        dropped (the work it would have stopped is done)."""
        self.depth += 1
        try:
            return fn(*args)
        finally:
            self.depth -= 1
            if self.pending and not self.depth:
                self.pending = False
                if reraise:
                    raise KeyboardInterrupt


def _run_with_progress(sim, total: float, on_chunk=None):
    if not err_console.is_terminal:
        # no bar: one line when the loop runs (what a script or a test can wait for)
        started: list[bool] = []

        def first(sim_t: float, wall: float) -> None:
            if not started:
                started.append(True)
                err_console.print(f"simulating {total:.2f} s", highlight=False)

        return sim.run(progress=first, on_chunk=on_chunk)
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("simulating"), BarColumn(),
                  TextColumn("{task.fields[sim]:6.2f} / {task.total:.2f} s sim"),
                  TextColumn("{task.fields[speed]:5.1f}x real time"), TimeElapsedColumn(),
                  console=err_console, transient=True) as bar:
        task = bar.add_task("sim", total=total, sim=0.0, speed=0.0)

        def report(sim_t: float, wall: float) -> None:
            bar.update(task, completed=min(sim_t, total), sim=sim_t,
                       speed=sim_t / wall if wall > 0 else 0.0)

        return sim.run(progress=report, on_chunk=on_chunk)


def _print_sim_summary(result, output: str, planned=None) -> None:
    s = result.summary()
    table = RichTable(title=f"{result.plan.name or 'simulation'} -> {output}", show_header=False,
                      box=None, title_justify="left")
    table.add_row("simulated", f"{s['sim_time']:.2f} s in {result.wall_time:.2f} s "
                               f"({s['realtime']:.0f}x real time)")
    table.add_row("distance", f"{s['distance']:.3f} m ({s['speed'] * 3.6:.2f} km/h)")
    table.add_row("steps", f"{int(s['steps'])} of {len(result.plan.steps)}")
    table.add_row("landing holds", f"{int(s['landing_holds'])} ({s['hold_time']:.2f} s in all)")
    table.add_row("largest tilt", f"{math.degrees(s['max_tilt']):.1f} deg")
    table.add_row("ZMP margin", f"{s['zmp_margin'] * 1000:+.1f} mm at worst, "
                                f"{s['zmp_margin_p05'] * 1000:+.1f} mm 5th percentile "
                                "(single support, measured)")
    if planned is not None:
        table.add_row("", f"{planned.single_worst * 1000:+.1f} mm at worst, "
                          f"{planned.single_p05 * 1000:+.1f} mm 5th percentile (planned)")
    table.add_row("terrain", f"{len(result.terrain)} bumps and pits")
    table.add_row("controllers", ", ".join(c for c in CONTROLLERS
                                           if result.options.enabled(c)) or "none")
    table.add_row("fell", "[bold red]yes[/]" if result.fell else "no")
    console.print(table)


# ---------------------------------------------------------------------- sweep

@main.command("sweep")
@click.argument("sweep_file", metavar="SWEEP.yaml", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "out_dir", required=True, metavar="DIR",
              type=click.Path(file_okay=False), help="The directory of results.csv, "
              "summary.csv (and runs/ with log: full).")
@click.option("--workers", type=click.IntRange(1, 4096), default=None, metavar="N",
              help="Local worker processes (default: one per core; 1: in this process). "
                   "With --ray auto: the CPUs of the local Ray.")
@click.option("--ray", "ray_address", metavar="ADDRESS|auto", default=None,
              help="Run on Ray: 'auto' starts a local Ray, ADDRESS (host:port of `ray start "
                   "--head`) joins a running cluster. Needs pip install 'hubowalk[ray]'.")
def sweep_cmd(sweep_file: str, out_dir: str, workers: int | None,
              ray_address: str | None) -> None:
    """Run many seeded simulations and count the falls: robustness statistics.

    SWEEP.yaml names plans, seeds, roughness levels, controller sets to disable and
    simulation options (a list value is a grid axis); every combination is one run, a
    deterministic function of its plan, terrain, seed and options. DIR/results.csv gets one
    row per run as it finishes; DIR/summary.csv the success rate per group (plan,
    roughness, disabled, options) with its 95 % Wilson interval, shown as a table.

    Running the same command again does only the runs still missing (and those that ended
    in an error). Ctrl-C stops the workers and keeps what finished.

    Exit status: 0 every run ran (falls are results); 1 some run had an error (its row
    says why); 2 bad input, nothing run; 130 interrupted.
    """
    from .sweep import SweepAborted, load_sweep, run_sweep

    try:
        sweep = load_sweep(sweep_file)
        outcome = run_sweep(sweep, out_dir, workers=workers, ray=ray_address,
                            reporter=_sweep_progress())
    except SweepAborted as exc:
        raise Verdict(str(exc)) from None
    except HubowalkError as exc:
        raise _input_error(exc) from None
    _print_sweep_summary(sweep, outcome, out_dir)
    if outcome.interrupted:
        err_console.print(f"interrupted: {outcome.ran} runs finished and kept in "
                          f"{os.path.join(out_dir, 'results.csv')}; run the same command "
                          "to do the rest")
        sys.exit(130)
    if outcome.errors:
        first = next(r for r in outcome.rows if r["error"])
        raise Verdict(f"{outcome.errors} of {len(outcome.rows)} runs had an error (the "
                      f"'error' column says why), first: {first['plan']} seed {first['seed']}:"
                      f" {first['error']}")


def _sweep_progress() -> Reporter:
    """The sweep's progress bar on stderr (:mod:`hubowalk.sweep`, with the simulator, is
    imported here, by the one command that needs it)."""
    from .sweep import Reporter

    class _SweepProgress(Reporter):
        """The sweep's progress bar on stderr: runs done, falls so far, errors, time left."""

        def __init__(self) -> None:
            self.bar: Progress | None = None
            self.falls = self.errors = self.todo = 0

        def start(self, total: int, skipped: int, retried: int, todo: int, where: str) -> None:
            if skipped:
                err_console.print(f"skipping {skipped} of {total} runs already in results.csv")
            if retried:
                err_console.print(f"running {retried} runs again that had an error")
            err_console.print(f"{todo} runs to do on {where}")
            self.todo = todo

        def begin(self) -> None:
            if not self.todo or not err_console.is_terminal:
                return
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self.bar = Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                                TextColumn("runs, {task.fields[falls]} falls, "
                                           "{task.fields[errors]} errors"),
                                TimeElapsedColumn(), TimeRemainingColumn(), TextColumn("left"),
                                console=err_console, transient=True)
            self.bar.start()
            self.task = self.bar.add_task("sweep", total=self.todo, falls=0, errors=0)

        def done(self, row: dict) -> None:
            self.falls += row["fell"] == "1"
            self.errors += bool(row["error"])
            if self.bar is not None:
                self.bar.update(self.task, advance=1, falls=self.falls, errors=self.errors)

        def close(self) -> None:
            if self.bar is not None:
                self.bar.stop()
                self.bar = None

    return _SweepProgress()


def _print_sweep_summary(sweep, outcome, out_dir: str) -> None:
    table = RichTable(title=f"{sweep.name or os.path.basename(sweep.source or 'sweep')} -> "
                            f"{out_dir}: success rate (95 % Wilson interval)",
                      title_justify="left")
    on = ("enabled",) if sweep.enable is not None else ()
    for col in ("plan", "roughness (m)", "disabled", *on, *sweep.option_columns):
        table.add_column(col, no_wrap=col in ("plan", "disabled", "enabled"))
    for col in ("runs", "falls", "success", "95 % interval", "errors"):
        table.add_column(col, justify="right")
    table.add_column("falls by cause")
    for g in outcome.summary:
        n = int(g["runs"])
        rate = f"{float(g['success']) * 100:.0f} %" if n else "-"
        ci = (f"{float(g['success_low']) * 100:.0f}-{float(g['success_high']) * 100:.0f} %"
              if n else "-")
        errors = int(g["errors"])
        table.add_row(g["plan"], f"{float(g['roughness']):g}", g["disabled"],
                      *(g[c] for c in on),
                      *(f"{float(g[c]):g}" for c in sweep.option_columns), str(n),
                      g["falls"], rate, ci, f"[red]{errors}[/]" if errors else "0",
                      escape(g["fall_causes"]))
    console.print(table)


# ---------------------------------------------------------------------- plot, render

@main.command("plot")
@click.argument("input_file", metavar="INPUT", type=click.Path())
@click.option("-o", "--output", "output", required=True, metavar="FIGURE",
              type=click.Path(dir_okay=False), help="The figure: .png, .svg or .pdf.")
@click.option("--kind", type=click.Choice(["profile", "marking", "forward", "zmp", "ft",
                                           "joints"]), default=None,
              help="Which figure (default: profile for a plan, zmp for a run).")
@click.option("--size", nargs=2, type=click.FloatRange(2.0, 40.0), default=(10.0, 6.0),
              show_default=True, metavar="W H", help="Figure size in inches.")
@click.option("--dpi", type=click.IntRange(30, 600), default=100, show_default=True)
def plot_cmd(input_file: str, output: str, kind: str | None, size, dpi: int) -> None:
    """Redraw the paper's figures from a plan or a run.

    INPUT is a plan (.yaml) or an MCAP file from `hubowalk plan` or `hubowalk simulate`,
    or the directory of a `hubowalk sweep` (success rate against roughness per plan with
    95 % intervals, and a gain grid as a heat map; --kind does not apply).

    \b
      profile   ankle and pelvis x against time, t1, t0, t2 marked (Fig. 5, 6)
      marking   pelvis sway and step period against time (Fig. 16)
      forward   step length and ankle trajectories, landing holds marked (Fig. 17)
      zmp       planned against measured ZMP inside the soles (runs)
      ft        ankle F/T forces and moments, controllers and landing holds (runs)
      joints    leg joints, planned or commanded against measured

    Needs matplotlib: pip install 'hubowalk[plot]'.
    """
    try:
        import matplotlib  # noqa: F401  (only to tell the user what is missing)
    except ImportError:
        raise InputError("plot needs matplotlib: pip install 'hubowalk[plot]'") from None
    from .atomic import atomic_path
    from .plots import FORMATS, load_walk, plot

    _check_output(output)
    click.get_current_context().with_resource(_exclusive(output))
    ext = os.path.splitext(output)[1].lower()
    if ext not in FORMATS:
        raise InputError(f"{output}: the figure must be .png, .svg or .pdf")
    directory = os.path.dirname(os.path.abspath(output))
    if os.path.isdir(input_file):      # a sweep's directory: success rates (hubowalk.sweepplot)
        from .sweepplot import plot_sweep

        try:
            what = plot_sweep(input_file, output, width=size[0], height=size[1], dpi=dpi)
        except HubowalkError as exc:
            raise _input_error(exc) from None
        console.print(f"{output}: {what}")
        return
    try:
        with _reading(input_file), _stage(f"reading {input_file}"):
            walk = load_walk(input_file)
        kind = kind or ("zmp" if walk.is_run else "profile")
        try:
            with atomic_path(output, suffix=ext) as tmp, _reading(input_file), \
                    _stage(f"drawing {output}"):
                plot(walk, kind, tmp, width=size[0], height=size[1], dpi=dpi)
        except OSError as exc:
            raise InputError(f"{output}: cannot write in {directory}: {exc.strerror}") \
                from None
    except HubowalkError as exc:
        raise _input_error(exc) from None
    console.print(f"{output}: {kind} of {walk.title}")


@main.command("render")
@click.argument("input_file", metavar="RUN.mcap", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "output", required=True, metavar="VIDEO",
              type=click.Path(dir_okay=False), help="The video: .mp4 or .gif.")
@click.option("--fps", type=click.FloatRange(1.0, 120.0), default=30.0, show_default=True)
@click.option("--size", nargs=2, type=click.IntRange(64, 3840), default=(640, 360),
              show_default=True, metavar="W H", help="Frame size in pixels.")
@click.option("--speed", type=click.FloatRange(0.05, 20.0), default=1.0, show_default=True,
              help="Playback speed against real time.")
@click.option("--at", "at", type=float, default=None, metavar="T",
              help="With a .png output: the one frame at time T (s; default mid-run).")
def render_cmd(input_file: str, output: str, fps: float, size, speed: float,
               at: float | None) -> None:
    """Render a simulated run to a video (.mp4, .gif) or one frame (.png), the camera
    following the robot.

    Offscreen MuJoCo rendering, with no display and no GPU: it uses MUJOCO_GL=egl (Mesa's
    libEGL) unless MUJOCO_GL says otherwise (osmesa: apt install libosmesa6). .mp4 needs
    imageio-ffmpeg, .gif Pillow: pip install 'hubowalk[plot]'.
    """
    _check_output(output)
    ext = os.path.splitext(output)[1].lower()
    if ext in (".png", ".gif", ".mp4"):
        click.get_current_context().with_resource(_exclusive(output))
    needs = {".png": ("PIL", "Pillow"), ".gif": ("PIL", "Pillow"),
             ".mp4": ("imageio_ffmpeg", "imageio-ffmpeg")}.get(ext)
    if needs is not None:
        try:
            __import__(needs[0])
        except ImportError:
            raise InputError(f"{output}: writing {ext} needs {needs[1]}: pip install "
                             "'hubowalk[plot]'") from None
    os.environ.setdefault("MUJOCO_GL", "egl")
    from .render import render_run

    try:
        with _reading(input_file), _count_bar("rendering frames", None) as report:
            n = render_run(input_file, output, fps=fps, width=size[0], height=size[1],
                           speed=speed, at=at, progress=report)
    except HubowalkError as exc:
        raise _input_error(exc) from None
    except OSError as exc:
        raise InputError(f"{output}: cannot write: {exc.strerror}") from None
    console.print(f"{output}: {n} frames at {fps:g} fps, {size[0]}x{size[1]}")


# ---------------------------------------------------------------------- check

@main.group("check")
def check_group() -> None:
    """Check a plan or a log against what the paper promises."""


#: topics whose signals must be C1: the references, not the measurements (nor the commands
#: of a simulation, which carry the feedback controllers' corrections)
CHECKED_TOPICS = ("/plan/pelvis", "/plan/ankle/left", "/plan/ankle/right", "/plan/joints")
#: simulation events where the controllers move the references on purpose
CONTROLLER_EVENTS = ("landing_hold_start", "landing_hold_end", "early_touch_down")


def _is_mcap(path: str) -> bool:
    from .mcaplog import is_mcap

    with _reading(path):  # refuses a pipe or a device before is_mcap opens it
        pass
    return is_mcap(path)


def _report_table(title: str, reports) -> RichTable:
    table = RichTable(title=title, title_justify="left")
    table.add_column("signal")
    table.add_column("pos jump", justify="right")
    table.add_column("at s", justify="right")
    table.add_column("tol", justify="right")
    table.add_column("vel jump", justify="right")
    table.add_column("at s", justify="right")
    table.add_column("tol", justify="right")
    table.add_column("")
    for r in reports:
        table.add_row(r.signal, f"{r.pos_jump:.2g}", f"{r.pos_time:.3f}", f"{r.pos_tol:.1g}",
                      f"{r.vel_jump:.2g}", f"{r.vel_time:.3f}", f"{r.vel_tol:.1g}",
                      "ok" if r.ok else "[bold red]BROKEN[/]")
    return table


def _short_phases_of_file(data) -> list[tuple[float, float]]:
    """The phases of the file's /plan/steps (start, swings split at t0, double supports,
    stop) too short for the sampled check at the file's sample period."""
    from .continuity import short_phases

    if "/plan/steps" not in data or "/plan/pelvis" not in data:
        return []
    t = data["/plan/pelvis"].t
    if len(t) < 2:
        return []
    bounds = [float(t[0]), float(t[-1])]
    for m in data["/plan/steps"].messages:
        for key in ("t1", "t0", "t2"):
            v = m.get(key)
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                bounds.append(float(v))
    return short_phases(bounds, float(np.median(np.diff(t))))


def _plan_of_file(path: str):
    """The plan a file of `hubowalk plan` was made from (its attached YAML), its rate and
    model, or None for any other file (a simulation, another writer's, no attachment)."""
    from mcap.reader import make_reader

    from .mcaplog import read_metadata
    from .plan import parse_plan

    meta = read_metadata(path).get("hubowalk", {})
    if meta.get("kind") != "plan" or not meta.get("rate"):
        return None
    with open(path, "rb") as fh:
        texts = [a for a in make_reader(fh, validate_crcs=True).iter_attachments()
                 if a.media_type == "application/yaml"]
    if len(texts) != 1:
        return None
    plan = parse_plan(texts[0].data.decode("utf-8"), f"{path} (its plan, {texts[0].name})")
    return plan, float(meta["rate"]), meta.get("model") or None


def _exact_sections(path: str, data, topics):
    """For a file of `hubowalk plan` that carries its plan: the plan's pieces checked exactly
    at every boundary, and every sample of the pose and joint topics against the closed form
    at its time. Returns (sections, topics judged exactly); none for other files."""
    from .continuity import check_against, check_pieces
    from .gait import CHANNELS, LEFT, PELVIS, RIGHT, generate
    from .joints import gait_config, plan_joints
    from .tables import table as topic_table

    with _reading(path):
        found = _plan_of_file(path)
    if found is None:
        return [], set()
    plan, rate, model_path = found
    model = _load_model(model_path, path)   # a model file: as given, else beside the log
    _check_size("check", None, plan.duration * rate + 1)
    traj = generate(plan, rate=rate, config=gait_config(plan, model))
    sections = [(f"analytic (the file's plan): {len(traj.pieces.t_start) - 1} piece "
                 "boundaries", check_pieces(traj.pieces, CHANNELS))]
    exact = set()
    bases = {"/plan/pelvis": PELVIS, "/plan/ankle/left": LEFT, "/plan/ankle/right": RIGHT}
    for topic in topics:
        with _reading(path):
            tab = topic_table(data[topic])
            got = {f"{topic}.{k}": v for k, v in tab.numeric().items()}
        if topic in bases:
            b = bases[topic]
            ref = {f"{topic}.{k}": traj.pos[:, b + i] for i, k in enumerate("x y z yaw".split())}
            angles: tuple[str, ...] = (f"{topic}.yaw",)
        elif topic == "/plan/joints":
            joints = plan_joints(model, traj)
            ref = {f"{topic}.{n}": joints.q[:, i] for i, n in enumerate(joints.names)}
            angles = ()
        else:
            continue
        sections.append((f"{topic}: {len(tab.time)} samples against the plan's closed form",
                         check_against(tab.time, got, traj.t, ref, angles)))
        exact.add(topic)
    return sections, exact


@check_group.command("continuity")
@click.argument("input_file", metavar="INPUT", type=click.Path(dir_okay=False))
def check_continuity(input_file: str) -> None:
    """Prove that every trajectory signal is C1, or show where it breaks.

    INPUT is a step plan (.yaml) or an MCAP file written by `hubowalk plan` or
    `hubowalk simulate`.

    For a plan, the jumps in position and velocity at every boundary between the closed-form
    pieces are evaluated exactly (tolerance 1e-9), and the trajectory sampled at the plan's
    rate is checked as a file would be. A file of `hubowalk plan` carries its plan: its
    pieces are checked exactly, and every sample of /plan/pelvis, /plan/ankle/* and
    /plan/joints must equal the closed form at its time. For other files, every signal of
    the reference topics is checked from its samples, with tolerances that follow the sample
    rate and the signal's acceleration around each sample (see hubowalk.continuity).

    Prints a table (signal, largest jump, where) and exits 1, naming the worst offenders,
    when any signal is broken.
    """
    from .continuity import MIN_PHASE_SAMPLES, check_pieces, check_samples, short_phases

    sections = []
    try:
        if _is_mcap(input_file):
            from .mcaplog import read_topics
            from .tables import table as topic_table

            with _reading(input_file), _stage(f"reading {input_file}"):
                # what is judged, and the steps and events that say where (the other
                # topics, /tf and /sim/* the most, are not decoded: a third of the time)
                data = read_topics(input_file, (*CHECKED_TOPICS, "/plan/steps", "/sim/events"))
            topics = [t for t in CHECKED_TOPICS if t in data]
            exclude = []
            if "/sim/events" in data:
                events = [(t, m) for t, m in zip(data["/sim/events"].t,
                                                 data["/sim/events"].messages)
                          if m.get("kind") in CONTROLLER_EVENTS]
                for t_ev, _ in events:
                    # the reference may change at the event and when the foot settles
                    exclude.append((t_ev - 0.025, t_ev + 0.025))
                if events:
                    console.print(f"{len(events)} landing events of the controllers (holds, "
                                  "touch-downs) are not judged: there the paper's controllers "
                                  "move the references on purpose")
            if not topics:
                raise InputError(f"{input_file}: no trajectory topics to check (looked for "
                                 f"{', '.join(CHECKED_TOPICS)})")
            exact = _exact_sections(input_file, data, topics)
            short = _short_phases_of_file(data)
            if short:
                exclude += short
                console.print(f"{len(short)} phases shorter than {MIN_PHASE_SAMPLES} samples "
                              "are not judged from the samples (see hubowalk.continuity)")
            sections += exact[0]
            for topic in topics:
                if topic in exact[1]:
                    continue
                with _reading(input_file):
                    tab = topic_table(data[topic])
                    signals = {f"{topic}.{k}": v for k, v in tab.numeric().items()}
                    if len(tab.time) > 1 and not np.all(np.diff(tab.time) > 0):
                        raise InputError(f"{input_file}: {topic}: the sample times do not "
                                         "increase")
                sections.append((f"{topic}: {len(tab.time)} samples",
                                 check_samples(tab.time, signals, exclude)))
        else:
            from .gait import CHANNELS, generate
            from .plan import load_plan

            plan = load_plan(input_file)
            _check_size("check", None, plan.duration * plan.rate + 1)
            traj = generate(plan)
            sections.append((f"analytic: {len(traj.pieces.t_start) - 1} piece boundaries",
                             check_pieces(traj.pieces, CHANNELS)))
            short = short_phases(traj.pieces.t_start.tolist() + [traj.pieces.end],
                                 1.0 / plan.rate)
            note = (f"; {len(short)} phases shorter than {MIN_PHASE_SAMPLES} samples not "
                    "judged (the analytic check above is exact)") if short else ""
            sections.append((f"sampled at {plan.rate:g} Hz: {len(traj.t)} samples{note}",
                             check_samples(traj.t, {c: traj.pos[:, i]
                                                    for i, c in enumerate(CHANNELS)}, short)))
    except HubowalkError as exc:
        raise _blame(exc, input_file) from None
    broken = []
    for title, reports in sections:
        console.print(_report_table(title, reports))
        broken += [r for r in reports if not r.ok]
    if broken:
        broken.sort(key=lambda r: -r.badness)
        worst = "; ".join(
            (f"{r.signal}: position jump {r.pos_jump:.3g} at t = {r.pos_time:.3f} s"
             if r.pos_jump > r.pos_tol else
             f"{r.signal}: velocity jump {r.vel_jump:.3g} at t = {r.vel_time:.3f} s")
            for r in broken[:5])
        raise Verdict(f"continuity broken in {len(broken)} signal(s): {worst}")
    console.print("continuity: every signal is C1")


# ---------------------------------------------------------------------- export

@main.group("export")
def export_group() -> None:
    """Turn a log into files other tools read."""


def _write_csv(path: str, time: np.ndarray, columns: dict) -> None:
    from .atomic import atomic_open

    with atomic_open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        names = list(columns)
        w.writerow(["time", *names])
        # column by column (a 1 kHz file has millions of cells): floats as their exact
        # repr, a missing value (None, NaN) empty, anything else as it is
        texts = [list(map(repr, np.asarray(time, dtype=float).tolist()))]
        for n in names:
            texts.append([("" if v != v else repr(v)) if type(v) is float
                          else "" if v is None else v for v in columns[n]])
        w.writerows(zip(*texts))


@export_group.command("csv")
@click.argument("input_file", metavar="INPUT.mcap", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "out_dir", required=True, metavar="DIR",
              type=click.Path(file_okay=False),
              help="Directory for the CSV files (made if missing).")
@click.option("--topic", "topics", multiple=True, metavar="TOPIC",
              help="Export only this topic (repeatable; default: every topic).")
def export_csv(input_file: str, out_dir: str, topics: Sequence[str]) -> None:
    """Write each topic of a hubowalk MCAP file as a CSV table.

    Writes DIR/<topic>.csv, the topic without its leading slash and with / replaced by .
    (/plan/ankle/left -> plan.ankle.left.csv). The first column is `time`, seconds from the
    start; the others are the topic's fields (see docs/interfaces.md), SI units.
    """
    from .mcaplog import LogError, list_topics, read_topics
    from .tables import csv_name
    from .tables import table as topic_table

    if not out_dir or not out_dir.strip():
        raise InputError(f"-o {out_dir!r}: the output directory is empty")
    try:
        with _reading(input_file):
            available = list_topics(input_file)
            wanted = list(dict.fromkeys(topics)) or list(available)
            missing = [t for t in wanted if t not in available]
            if missing:
                raise InputError(f"{input_file}: no topic {missing[0]!r} (topics: "
                                 f"{', '.join(sorted(available))})")
            with _count_bar(f"reading {input_file}",
                            sum(available[t][1] for t in wanted)) as tell:
                data = read_topics(input_file, wanted, progress=tell)
            with _stage(f"tabulating {len(wanted)} topics"):
                tables = {topic: topic_table(data[topic]) for topic in wanted if topic in data}
    except (HubowalkError, LogError) as exc:
        raise _input_error(exc) from None
    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{out_dir}: cannot make the directory: {exc.strerror}") from None
    for topic in wanted:
        if topic not in data:  # a registered topic with no messages
            continue
        tab = tables[topic]
        path = os.path.join(out_dir, csv_name(topic))
        try:
            _write_csv(path, tab.time, tab.columns)
        except OSError as exc:
            raise InputError(f"{path}: cannot write: {exc.strerror}") from None
        console.print(f"{path}: {len(tab.time)} rows, {len(tab.columns)} columns")


@export_group.command("ros2")
@click.argument("input_file", metavar="INPUT.mcap", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "output", required=True, metavar="OUT.mcap",
              type=click.Path(dir_okay=False), help="The ROS 2 bag file to write.")
def export_ros2_cmd(input_file: str, output: str) -> None:
    """Write a hubowalk log as a ROS 2 bag (rosbag2, MCAP storage, CDR messages).

    Standard types: sensor_msgs/JointState (joints, commands), geometry_msgs/PoseStamped
    (poses), PointStamped (measured ankles, ZMP), WrenchStamped (F/T), sensor_msgs/Imu,
    tf2_msgs/TFMessage (/tf; fixed joints on /tf_static), std_msgs/String (the URDF on
    /robot_description, latched; steps, events and controllers as JSON), rcl_interfaces/Log.
    Needs the rosbags package (pip install 'hubowalk[ros2]').
    """
    from .ros2 import export_ros2

    try:
        counts = export_ros2(input_file, output)
    except HubowalkError as exc:
        raise _input_error(exc) from None
    console.print(f"{output}: {sum(counts.values())} messages on {len(counts)} topics "
                  "(rosbag2, MCAP storage, CDR)")


@main.command("recover")
@click.argument("partial", metavar="PARTIAL", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "output", required=True, metavar="OUT.mcap",
              type=click.Path(dir_okay=False), help="The complete MCAP file to write.")
def recover_cmd(partial: str, output: str) -> None:
    """Turn the partial file a killed run left (OUT.mcap.partial) into a complete file.

    Keeps every message up to the last chunk the run finished (a streaming simulation
    finishes one every second of simulated time), checked against its CRC, and writes them
    with an index and a summary. PARTIAL is removed when it is OUT.mcap's own
    (OUT.mcap.partial), else left as it was.
    """
    from .recover import recover

    try:
        r = recover(partial, output)
    except HubowalkError as exc:
        raise _input_error(exc) from None
    console.print(f"{output}: {r.messages} messages recovered, up to t = {r.end_time:.3f} s")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
