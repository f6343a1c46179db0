"""Does the robot walk the way it was planned? Every shipped plan on a flat floor, measured
from the files' own quantities: lift-offs and touch-downs from the ankle F/T sensors against
the plan's steps, the pelvis sway at mid-swing against the planned sway, travel and turn.

- lift-off: the swing foot's normal force first under 30 N; touch-down: then over a fifth of
  the robot's weight; each compared with the step's t1 and t2 (schedule time mapped to
  simulation time, so landing holds do not count as late);
- sway: the pelvis's distance from the centre line between the planned feet at mid-swing,
  against the planned pelvis's (median and worst ratio over the steps after the second);
- unloading: stretches of 20 ms or more where a foot goes under 30 N outside its swings;
- travel: the pelvis from start to end against the plan; turn: its yaw against the plan's;
- peak: the largest normal force on a foot over the robot's weight; air: time with both feet
  under 20 N.

Run: python benchmarks/walk_as_planned.py [--disable NAME,...] [--enable NAME,...] [--lift M]
[--unseen] [--delays] [PLAN.yaml ...]

``--delays`` adds a column: how far the swing ankle's measured height lags its reference (the
time shift of the reference that fits it best over the middle 70 % of each swing, median over
the steps) and how far the pelvis's sway lags the planned one (across the line between the
planned feet, over the walk), ms.

``--unseen`` walks instead seven plans that are not shipped (:data:`UNSEEN`: forward 120 mm
steps at 0.6 s, 150 mm at 1.2 s, backward 100 mm at 1.0 s, marking time at 1.1 s with 30 %
double support, side steps of 60 mm left at 0.9 s and 50 mm right at 1.0 s, 15 deg turns at
0.7 s), written to a temporary directory.

With ``--courses A-B [--roughness M]`` it counts instead the falls on the seeded courses A..B
(default roughness 0.01 m) of each plan, side by side: the default controllers with the
``--enable``d ones against the default controllers without the ``--disable``d ones (``--disable
compliance``: does the robot stay up as well with the load feed-forward as without it?).
(default: every shipped plan; ``--lift`` sets every step's lift, m)
"""

from __future__ import annotations

import dataclasses
import math
import os
import platform
import sys
from multiprocessing import Pool
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

#: plans not shipped, for ``--unseen`` (name: plan file text; turns in degrees)
UNSEEN = {
    "fwd_p06": "defaults: {period: 0.6}\nsteps:\n  - {stride: 0.12, repeat: 10}\n"
               "  - {stride: 0.0}\n",
    "fwd_p12": "defaults: {period: 1.2}\nsteps:\n  - {stride: 0.15, repeat: 6}\n"
               "  - {stride: 0.0}\n",
    "back_p10": "defaults: {period: 1.0}\nsteps:\n  - {stride: -0.1, repeat: 6}\n"
                "  - {stride: 0.0}\n",
    "mark_p11_dsp": "defaults: {period: 1.1, dsp_ratio: 0.3}\nsteps:\n"
                    "  - {stride: 0.0, repeat: 8}\n",
    "side_left_p09": "first_swing: left\ndefaults: {period: 0.9}\nsteps:\n"
                     + "  - {side: 0.06}\n  - {side: 0.0}\n" * 4,
    "side_right_p10": "first_swing: right\ndefaults: {period: 1.0}\nsteps:\n"
                      + "  - {side: 0.05}\n  - {side: 0.0}\n" * 3,
    "turn_p07": "first_swing: left\ndefaults: {period: 0.7}\nsteps:\n"
                "  - {turn: 15, repeat: 8}\n  - {turn: 0}\n",
}


def unseen_plans() -> list[str]:
    """:data:`UNSEEN` written as plan files into a temporary directory (their paths)."""
    import tempfile

    d = Path(tempfile.mkdtemp(prefix="unseen_plans_"))
    for name, text in UNSEEN.items():
        (d / f"{name}.yaml").write_text(f"name: {name}\n" + text)
    return [str(d / f"{name}.yaml") for name in sorted(UNSEEN)]


def _unloaded(t: np.ndarray, fz: np.ndarray, weight: float) -> list[tuple[float, float]]:
    """(start, end) of each stretch from under 30 N to over a fifth of the weight."""
    out, i, n = [], 0, len(t)
    while i < n:
        if fz[i] < 30.0:
            j = i
            while j < n and fz[j] <= weight / 5.0:
                j += 1
            out.append((t[i], t[j] if j < n else math.nan))
            i = j
        else:
            i += 1
    return out


def measure(path: str, disable: frozenset[str] = frozenset(),
            lift: float | None = None, enable: frozenset[str] = frozenset()) -> dict[str, float]:
    from hubowalk.model import RobotModel
    from hubowalk.plan import load_plan
    from hubowalk.simulate import SimOptions, Simulator

    plan = load_plan(path)
    if lift is not None:
        plan = dataclasses.replace(plan, steps=tuple(dataclasses.replace(s, lift=lift)
                                                     for s in plan.steps))
    model = RobotModel.load()
    res = Simulator(plan, model, SimOptions(disable=disable, enable=enable)).run()
    t, log = res.t, res.log
    weight = 9.81 * model.mass
    sched = log["sched"][:, 0]
    fz = {s: log[f"ft_{s}"][:, 2] for s in ("left", "right")}
    stretches = {s: _unloaded(t, fz[s], weight) for s in fz}
    used, lift, land = set(), [], []

    def sim_time(ts: float) -> float:
        return float(t[min(int(np.searchsorted(sched, ts - 1e-9)), len(t) - 1)])

    for rec in res.records:
        t1, t2 = sim_time(rec.t1), sim_time(rec.t2)
        best, overlap = None, 0.0
        for k, (a, b) in enumerate(stretches[rec.swing]):
            o = min(b if math.isfinite(b) else t[-1], t2) - max(a, t1)
            if o > overlap:
                best, overlap = k, o
        if best is None:
            continue
        used.add((rec.swing, best))
        a, b = stretches[rec.swing][best]
        lift.append(a - t1)
        land.append(b - t2)
    unload = [b - a for s in stretches for k, (a, b) in enumerate(stretches[s])
              if (s, k) not in used and math.isfinite(b) and b - a >= 0.02]
    ref, pel = log["ref"], log["pelvis"]
    ratios = []
    for rec in res.records[2:]:
        i = int(np.searchsorted(sched, 0.5 * (rec.t1 + rec.t2) - 1e-9))
        if i >= len(t):
            break
        c = 0.5 * (ref[i, 4:6] + ref[i, 8:10])
        n = np.array([-math.sin(ref[i, 3]), math.cos(ref[i, 3])])
        planned = float((ref[i, 0:2] - c) @ n)
        if abs(planned) > 1e-3:
            ratios.append(float((pel[i, 0:2] - c) @ n) / planned)
    both = np.abs(np.r_[lift, land])
    # the delays (s) behind the plan: the swing ankle's height over the middle 70 % of each
    # swing, the pelvis's sway across the line between the planned feet over the walk
    shifts = np.arange(-0.02, 0.1, 0.001)

    def delay(measured: np.ndarray, reference: np.ndarray, i1: int, i2: int) -> float:
        err = [np.mean((measured[i1:i2] - np.interp(t[i1:i2] - s, t, reference)) ** 2)
               for s in shifts]
        return float(shifts[int(np.argmin(err))])

    feet = []
    for rec in res.records[1:-1]:
        b = 6 if rec.swing == "left" else 10
        i1 = int(np.searchsorted(sched, rec.t1 + 0.15 * (rec.t2 - rec.t1)))
        i2 = int(np.searchsorted(sched, rec.t1 + 0.85 * (rec.t2 - rec.t1)))
        if i2 - i1 >= 5:
            feet.append(delay(log[f"ankle_{rec.swing}"][:, 2], ref[:, b], i1, i2))
    yaw = ref[:, 3]
    across = np.c_[-np.sin(yaw), np.cos(yaw)]                       # (N, 2)
    mid = 0.5 * (ref[:, 4:6] + ref[:, 8:10])
    i1 = int(np.searchsorted(sched, res.records[1].t1)) if len(res.records) > 2 else 0
    i2 = int(np.searchsorted(sched, res.records[-2].t2)) if len(res.records) > 2 else 0
    sway_delay = delay(np.sum((pel[:, :2] - mid) * across, 1),
                       np.sum((ref[:, :2] - mid) * across, 1), i1, i2) \
        if i2 - i1 >= 10 else math.nan
    return {"fell": float(res.fell),
            "foot_delay_ms": 1000 * float(np.median(feet)) if feet else math.nan,
            "sway_delay_ms": 1000 * sway_delay,
            "lift_off_ms": 1000 * float(np.median(np.abs(lift))),
            "lift_off_mean_ms": 1000 * float(np.mean(lift)),
            "touch_down_ms": 1000 * float(np.median(np.abs(land))),
            "touch_down_mean_ms": 1000 * float(np.mean(land)),
            "worst_ms": 1000 * float(both.max()) if both.size else math.nan,
            "sway": float(np.median(ratios)) if ratios else math.nan,
            "sway_min": float(np.min(ratios)) if ratios else math.nan,
            "unloads": float(len(unload)),
            "travel": float(np.hypot(*(pel[-1, :2] - pel[0, :2]))),
            "travel_plan": float(np.hypot(*(ref[-1, :2] - ref[0, :2]))),
            "turn_deg": math.degrees(float(pel[-1, 5] - pel[0, 5])),
            "turn_plan_deg": math.degrees(float(ref[-1, 3] - ref[0, 3])),
            "peak": float(max(fz["left"].max(), fz["right"].max()) / weight),
            "air_s": 0.01 * float(np.sum((fz["left"] < 20.0) & (fz["right"] < 20.0)))}


def _job(args: tuple[str, frozenset[str], float | None, frozenset[str]]) -> dict[str, float]:
    return measure(*args)


def _fell(args: tuple[str, int, float, frozenset[str], frozenset[str]]) -> bool:
    from hubowalk.model import RobotModel
    from hubowalk.plan import load_plan
    from hubowalk.simulate import SimOptions, Simulator

    path, seed, roughness, enable, disable = args
    opt = SimOptions(seed=seed, roughness=roughness, enable=enable, disable=disable)
    return Simulator(load_plan(path), RobotModel.load(), opt).run(log="none").fell


def courses(plans: list[str], seeds: range, roughness: float, enable: frozenset[str],
            disable: frozenset[str]) -> None:
    print(f"falls on seeded courses {seeds.start}-{seeds.stop - 1} at {roughness * 1000:g} mm "
          f"(with: the defaults and {', '.join(sorted(enable)) or 'nothing'} enabled; without: "
          f"the defaults less {', '.join(sorted(disable)) or 'nothing'})\n")
    print("| plan | with | without |\n|---|---|---|")
    with Pool(os.cpu_count() or 1) as pool:
        for p in plans:
            jobs = [(p, s, roughness, e, d) for e, d in ((enable, frozenset()),
                                                          (frozenset(), disable)) for s in seeds]
            fell = pool.map(_fell, jobs)
            n = len(seeds)
            print(f"| {Path(p).stem} | {sum(fell[:n])} of {n} | {sum(fell[n:])} of {n} |",
                  flush=True)


def main() -> None:
    argv, disable, enable, lift = sys.argv[1:], frozenset(), frozenset(), None
    seeds, roughness, unseen, delays = None, 0.01, False, False
    while argv and argv[0].startswith("--"):
        opt = argv.pop(0)
        if opt == "--disable":
            disable = frozenset(n for n in argv.pop(0).split(",") if n)
        elif opt == "--enable":
            enable = frozenset(n for n in argv.pop(0).split(",") if n)
        elif opt == "--courses":
            a, _, b = argv.pop(0).partition("-")
            seeds = range(int(a), int(b or a) + 1)
        elif opt == "--roughness":
            roughness = float(argv.pop(0))
        elif opt == "--lift":
            lift = float(argv.pop(0))
        elif opt == "--unseen":
            unseen = True
        elif opt == "--delays":
            delays = True
        else:
            sys.exit(f"unknown option {opt}")
    plans = argv or (unseen_plans() if unseen else
                     sorted(str(p) for p in (ROOT / "plans").glob("*.yaml")))
    if seeds is not None:
        courses(plans, seeds, roughness, enable, disable)
        return
    if disable or enable or lift is not None:
        print(f"disabled: {', '.join(sorted(disable)) or 'none'}; enabled: "
              f"{', '.join(sorted(enable)) or 'none'}; lift: "
              f"{'as planned' if lift is None else f'{lift} m'}\n")
    print("| plan | fell | lift-off late, median (mean) | touch-down, median (mean) | worst | "
          "sway / plan (worst) | unloadings | travel / plan | turn / plan | peak / weight | "
          "airborne |" + (" swing foot / sway delay |" if delays else ""))
    print("|" + "---|" * (12 if delays else 11))
    with Pool(os.cpu_count() or 1) as pool:
        for p, d in zip(plans, pool.map(_job, [(p, disable, lift, enable) for p in plans])):
            print(f"| {Path(p).stem} | {int(d['fell'])} | {d['lift_off_ms']:.0f} "
                  f"({d['lift_off_mean_ms']:+.0f}) ms | {d['touch_down_ms']:.0f} "
                  f"({d['touch_down_mean_ms']:+.0f}) ms | {d['worst_ms']:.0f} ms | "
                  f"{d['sway']:.2f} ({d['sway_min']:.2f}) | {d['unloads']:.0f} | "
                  f"{d['travel']:.3f} / {d['travel_plan']:.3f} m | {d['turn_deg']:.0f} / "
                  f"{d['turn_plan_deg']:.0f} deg | {d['peak']:.2f} | {d['air_s']:.2f} s |"
                  + (f" {d['foot_delay_ms']:.0f} / {d['sway_delay_ms']:.0f} ms |" if delays
                     else ""), flush=True)
    print(f"\n{platform.machine()}, {os.cpu_count()} cores, Python {sys.version.split()[0]}")


if __name__ == "__main__":
    main()
