"""The balanced pelvis mode against the paper mode, side by side, on the same footsteps.

``python benchmarks/bench_balanced.py [--quick]`` prints, for KHR-3:

- the planned whole-body ZMP margins (Pinocchio; every piece on a 0.5 ms grid with both its
  ends, :func:`hubowalk.zmp.planned_margins`) of 20 steps of 150 mm at 0.8 s (the issue's
  comparison with placo) and of the shipped plans, in both modes: the time outside the
  support polygon, the worst margin, the 5th percentile in single support (steady steps
  only for the 20-step walk);
- the largest pelvis acceleration jump at a piece boundary (closed forms on both sides);
- what it costs: planning the whole walk (batch ``generate`` at 100 Hz) and choosing one step
  online (``WalkGenerator``: pushing a step and building it; CPU time, the least of several
  runs per step), median and 95th percentile; and with one step queued ahead (the two-step
  horizon of side steps, on side_step.yaml and the random side walks);
- side_step.yaml varied (periods, double supports, widths: :func:`side_step_grid`): the
  balanced mode's verdict, kept or refused, against Pinocchio's ZMP of the same plan
  generated with the refusal off;
- random balanced plans (:func:`random_plans`, the family of
  :mod:`hubowalk.random_plans`): how many stay inside, how many are refused
  (``InfeasibleStepError``), and for the others the worst moment (step, phase, axis:
  :func:`worst_moment`);
- random side walks (:func:`hubowalk.random_plans.random_side_walk`): kept or refused,
  against Pinocchio's ZMP with the refusal off;
- the same footsteps in placo when ``import placo`` works (benchmarks/placo_walk.py), else
  placo 0.10.2's figures as the issue printed them.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

from hubowalk.gait import (
    PELVIS,
    GaitConfig,
    InfeasibleStepError,
    PieceTable,
    WalkGenerator,
    X,
    Y,
    build,
    generate,
)
from hubowalk.joints import UnreachableError, gait_config
from hubowalk.model import RobotModel
from hubowalk.plan import Plan, Step, load_plan, parse_plan
from hubowalk.random_plans import random_plan, random_side_walk
from hubowalk.zmp import PinocchioModel, margins_on_grid

ROOT = Path(__file__).resolve().parent.parent

#: placo 0.10.2 on the same URDF and footsteps, as measured in the issue (not re-run here)
PLACO_PRINTED = {"outside": 0.88, "worst": -18.0, "p05": 59.6, "jump": 0.37, "plan_ms": 269.0,
                 "replan_ms": 8.8}


def steady_walk(mode: str, n: int = 20) -> Plan:
    return Plan(steps=(Step(stride=0.15, period=0.8),) * n + (Step(period=0.8),),
                pelvis=mode, name="20 x 150 mm at 0.8 s")


def margins(plan: Plan, model: RobotModel, pm: PinocchioModel, steady_only: bool,
            resolution: float) -> dict[str, float]:
    gen = build(plan.steps, gait_config(plan, model))
    table = PieceTable.from_pieces(gen.pieces)
    t, k, _, margin, single = margins_on_grid(model, table, tuple(gen.records), resolution, pm)
    w = (table.t_end - table.t_start)[k] / np.bincount(k)[k]
    sel = single.copy()
    if steady_only:
        steady = np.zeros(len(t), bool)
        for r in gen.records[2:-2]:
            steady |= (t >= r.t1) & (t <= r.t2)
        sel &= steady
    ss, ws = margin[sel], w[sel]
    order = np.argsort(ss)
    p05 = ss[order][np.searchsorted(np.cumsum(ws[order]), 0.05 * ws.sum())]
    jumps = np.abs(table.acceleration_jumps()[:, [PELVIS + X, PELVIS + Y]]).max(axis=1)
    return {"outside": 100.0 * w[margin < 0].sum() / w.sum(), "worst": 1000 * margin.min(),
            "ss_worst": 1000 * ss.min(), "p05": 1000 * p05, "jump": float(jumps.max())}


def step_costs(plan: Plan, repeats: int, ahead: int = 0) -> np.ndarray:
    """CPU time (ms; ``time.thread_time``, so that other processes on the shared machine
    count less) of pushing each step and building it online, the least of ``repeats``
    runs, one per step after the first (``ahead``: steps queued beyond the one built, 1
    for the two-step horizon)."""
    cfg = GaitConfig.from_plan(plan)
    best = np.full(len(plan.steps) - 1 - ahead, np.inf)
    for _ in range(repeats):
        gen = WalkGenerator(cfg)
        for step in plan.steps[:1 + ahead]:
            gen.push(step)
        gen.sample(0.0)
        gen.sample(gen.end_time)                         # the start and the first step
        for i, step in enumerate(plan.steps[1 + ahead:]):
            t0 = time.thread_time_ns()
            gen.push(step)
            gen.sample(gen.end_time)                     # builds exactly the next phase
            best[i] = min(best[i], time.thread_time_ns() - t0)
    return best / 1e6


def per_step_cost(plan: Plan, repeats: int, ahead: int = 0) -> tuple[float, float]:
    """Median and 95th percentile (ms) of :func:`step_costs`."""
    best = step_costs(plan, repeats, ahead)
    return float(np.median(best)), float(np.percentile(best, 95))


def side_walk_costs(repeats: int, n: int) -> np.ndarray:
    """:func:`step_costs` with one step queued ahead over the random side walks ``0 ..
    n-1`` that are kept (the refused ones raise before their end)."""
    out = []
    for i in range(n):
        try:
            out.append(step_costs(random_side_walk(i), repeats, ahead=1))
        except InfeasibleStepError:
            continue
    return np.concatenate(out)


def plan_cost(plan: Plan, repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        t0 = time.thread_time()
        generate(plan, rate=100)
        best = min(best, time.thread_time() - t0)
    return 1000 * best


def worst_moment(plan: Plan, model: RobotModel, pm: PinocchioModel, resolution: float
                 ) -> str:
    """Where a plan's planned ZMP is furthest outside: the step, the phase, the fraction of
    the swing, and the ZMP in the support foot's frame (along, across)."""
    gen = build(plan.steps, gait_config(plan, model))
    table = PieceTable.from_pieces(gen.pieces)
    t, k, zmp, margin, _ = margins_on_grid(model, table, tuple(gen.records), resolution, pm)
    j = int(np.argmin(margin))
    piece = int(k[j])
    kind, index = table.kind[piece], int(table.step[piece])
    where = (f"{margin[j] * 1000:.0f} mm at t = {t[j]:.3f} s, {kind} "
             f"({1000 * (table.t_end[piece] - table.t_start[piece]):.1f} ms long)")
    if index >= 0:
        r = gen.records[index]
        foot = r.support if kind == "swing" else r.landing
        c, s_ = math.cos(foot[2]), math.sin(foot[2])
        d = zmp[j] - np.array(foot[:2])
        st = r.step
        where += (f" of step {index} at tau {(t[j] - r.t1) / (r.t2 - r.t1):.2f} "
                  f"(T {st.period:.2f} s, dsp {st.dsp_ratio:.2f}, stride {r.f:+.3f} after "
                  f"{r.b:+.3f}, side {st.side:.3f}, turn {math.degrees(st.turn):+.0f} deg); "
                  f"ZMP from the {'support' if kind == 'swing' else 'landing'} ankle "
                  f"{1000 * (c * d[0] + s_ * d[1]):+.0f} along, "
                  f"{1000 * (-s_ * d[0] + c * d[1]):+.0f} across mm")
    return where


def random_side_walks(model: RobotModel, pm: PinocchioModel, n: int) -> None:
    """Side walks ``0 .. n-1`` (:func:`hubowalk.random_plans.random_side_walk`): kept or
    refused, against Pinocchio's ZMP of the same walk generated with the refusal off."""
    kept, refused, wrong = [], [], []
    for i in range(n):
        plan = random_side_walk(i)
        cfg = gait_config(plan, model)
        try:
            build(plan.steps, cfg)
            verdict = None
        except InfeasibleStepError as exc:
            verdict = str(exc)
        off = dataclasses.replace(cfg, balance=dataclasses.replace(
            cfg.balance, refuse_beyond=math.inf, refuse_beyond_across=math.inf))
        gen = build(plan.steps, off)
        table = PieceTable.from_pieces(gen.pieces)
        try:
            worst = margins_on_grid(model, table, tuple(gen.records), 2e-3, pm)[3].min()
        except UnreachableError:
            worst = -math.inf
        st = plan.steps[0]
        what = (f"  walk {i} (T {st.period:.2f} s, dsp {st.dsp_ratio:.2f}, side "
                f"{1000 * st.side:.0f} mm, stride {1000 * st.stride:+.0f} mm, turn "
                f"{math.degrees(st.turn):+.1f} deg): ")
        if verdict is None:
            kept.append(1000 * worst)
            if worst <= 0.0:
                wrong.append(what + f"kept, {1000 * worst:+.1f} mm")
        else:
            refused.append(what + f"{verdict.split(': ')[0]}, {1000 * worst:+.0f} mm "
                           "planned anyway")
            if worst > 0.0:
                wrong.append(refused[-1])
    print(f"random side walks: {len(kept)} of {n} kept (worst margin "
          f"{min(kept, default=math.nan):+.1f} to {max(kept, default=math.nan):+.1f} mm), "
          f"{len(refused)} refused, {len(wrong)} judged wrongly")
    for line in refused + [w + " WRONG" for w in wrong]:
        print(line[:300])


def random_plans(model: RobotModel, pm: PinocchioModel, n: int, per_step: bool) -> None:
    """Balanced random plans ``0 .. n-1`` of the family
    :func:`hubowalk.random_plans.random_plan` (constant parameters, or every step drawn
    anew; tests/test_balanced.py checks a few seeds of the same family). Each plan is inside
    the support polygon, refused (the step named), out of the legs' reach or limits, or
    outside: then where (:func:`worst_moment`)."""
    from hubowalk.zmp import planned_margins

    inside, refused, unreachable, outside = 0, [], [], []
    for i in range(n):
        plan = random_plan(i, per_step)
        try:
            m = planned_margins(plan, model, 2e-3, pm=pm)
        except InfeasibleStepError as exc:
            refused.append(f"  plan {i} refused: {exc}")
            continue
        except UnreachableError as exc:
            unreachable.append(f"  plan {i} unreachable: {exc}")
            continue
        if m.worst > 0.0:
            inside += 1
        else:
            outside.append(f"  plan {i} outside: {worst_moment(plan, model, pm, 2e-3)}")
    kind = "every step drawn" if per_step else "constant parameters"
    print(f"random plans, {kind}: {inside} of {n} inside the support polygon, "
          f"{len(refused)} refused, {len(unreachable)} out of the legs' reach or limits, "
          f"{len(outside)} outside")
    for line in refused + unreachable + outside:
        print(line[:300])


def side_step_grid(model: RobotModel, pm: PinocchioModel, resolution: float,
                   quick: bool) -> None:
    """side_step.yaml's side steps over periods, double supports and widths: the balanced
    mode's verdict (kept, or refused naming the step) against the planned whole-body ZMP
    (Pinocchio) of the same plan generated with the refusal off: a kept plan must be
    inside the support polygon, a refused one outside."""
    text0 = (ROOT / "plans" / "side_step.yaml").read_text()
    periods, dsps, sides = ((0.9, 1.2), (0.1,), (0.06, 0.08)) if quick else \
        ((0.7, 0.9, 1.2), (0.1, 0.2, 0.3), (0.02, 0.04, 0.06, 0.08, 0.10))
    agree = total = 0
    print("side steps (side_step.yaml varied; verdict, worst margin with the refusal off):")
    for period in periods:
        for dsp in dsps:
            row = []
            for side in sides:
                text = (text0.replace("side: 0.08", f"side: {side}")
                        .replace("period: 0.9", f"period: {period}")
                        .replace("dsp_ratio: 0.1", f"dsp_ratio: {dsp}"))
                plan = dataclasses.replace(parse_plan(text), pelvis="balanced")
                cfg = gait_config(plan, model)
                try:
                    build(plan.steps, cfg)
                    verdict = "kept"
                except InfeasibleStepError as exc:
                    verdict = "refused " + str(exc).split(" (")[0]
                off = dataclasses.replace(cfg, balance=dataclasses.replace(
                    cfg.balance, refuse_beyond=math.inf, refuse_beyond_across=math.inf))
                gen = build(plan.steps, off)
                table = PieceTable.from_pieces(gen.pieces)
                try:
                    worst = margins_on_grid(model, table, tuple(gen.records), resolution,
                                            pm)[3].min()
                except UnreachableError:       # a joint past its limit: no plan either
                    worst = -math.inf
                total += 1
                agree += (worst > 0.0) == (verdict == "kept")
                row.append(f"{1000 * side:3.0f} mm {verdict:14s} {1000 * worst:+5.0f}")
            print(f"  T {period:.1f} s dsp {dsp:.1f}: " + " | ".join(row))
    print(f"  the verdict agrees with Pinocchio on {agree} of {total}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer repeats, coarser grid")
    args = ap.parse_args()
    repeats = 3 if args.quick else 15
    resolution = 2e-3 if args.quick else 5e-4
    import pinocchio

    print(f"machine: {platform.machine()}  python {platform.python_version()} "
          f"numpy {np.__version__} pinocchio {pinocchio.__version__}")
    model = RobotModel.load()
    pm = PinocchioModel(model)

    print("\n20 steps of 150 mm at 0.8 s (dsp 5 %), KHR-3, planned whole-body ZMP:")
    print(f"{'':10s} {'outside':>8s} {'worst':>8s} {'ss p05':>8s} {'jump':>9s} "
          f"{'plan':>8s} {'per step':>16s}")
    rows = {}
    for mode in ("paper", "balanced"):
        plan = steady_walk(mode)
        m = margins(plan, model, pm, steady_only=True, resolution=resolution)
        med, p95 = per_step_cost(plan, repeats)
        rows[mode] = (m, plan_cost(plan, repeats), med, p95)
        print(f"{mode:10s} {m['outside']:7.2f}% {m['worst']:7.1f}mm {m['p05']:7.1f}mm "
              f"{m['jump']:6.3f}m/s2 {rows[mode][1]:6.1f}ms {med:6.3f}/{p95:6.3f} ms")
    pl = PLACO_PRINTED
    try:
        sys.path.insert(0, str(Path(__file__).parent))
        from placo_walk import placo_steady_walk
        pl = placo_steady_walk(model, pm)
        label = "placo (run)"
    except ImportError:
        label = "placo*"
    print(f"{label:10s} {pl['outside']:7.2f}% {pl['worst']:7.1f}mm {pl['p05']:7.1f}mm "
          f"{pl['jump']:6.3f}m/s2 {pl['plan_ms']:6.1f}ms {pl['replan_ms']:6.1f} ms a replan")
    if label == "placo*":
        print("  * placo 0.10.2 as printed in the issue (placo is not importable here)")
    b, p = rows["balanced"], rows["paper"]
    print(f"balanced / paper per step: {b[2] / p[2]:.1f}x; balanced / placo replan: "
          f"{b[2] / pl['replan_ms']:.3f}x")

    side = dataclasses.replace(load_plan(ROOT / "plans" / "side_step.yaml"), pelvis="balanced")
    sm, sp = per_step_cost(side, repeats, ahead=1)
    fm, fp = per_step_cost(steady_walk("balanced"), repeats, ahead=1)
    print(f"one step queued ahead: side_step.yaml (every swing chosen with the next, the "
          f"two-step horizon) {sm:.3f}/{sp:.3f} ms a step; the 150 mm walk {fm:.3f}/{fp:.3f} ms")
    rs = side_walk_costs(repeats, 12 if args.quick else 40)
    print(f"  the random side walks that are kept ({len(rs)} steps): median "
          f"{np.median(rs):.3f}, p95 {np.percentile(rs, 95):.3f}, worst {rs.max():.3f} ms a step "
          f"(CPU time, least of {repeats})")

    print("\nshipped plans (worst anywhere; single support: worst and p05; time outside):")
    for path in sorted((ROOT / "plans").glob("*.yaml")):
        base = load_plan(path)
        out = []
        for mode in ("paper", "balanced"):
            try:
                m = margins(dataclasses.replace(base, pelvis=mode), model, pm, False, resolution)
                out.append(f"{mode} {m['worst']:7.1f} {m['ss_worst']:7.1f} {m['p05']:6.1f} mm "
                           f"{m['outside']:5.2f}% jump {m['jump']:5.2f}")
            except UnreachableError as exc:
                out.append(f"{mode} unreachable: {str(exc).split(': ', 1)[-1][:60]}")
            except InfeasibleStepError as exc:
                out.append(f"{mode} refused: {str(exc).split(': ', 1)[0]}: "
                           f"{str(exc).split('(', 2)[2].split(',')[0]}")
        print(f"{path.name:22s} " + " | ".join(out))
    print()
    side_step_grid(model, pm, 2e-3, args.quick)
    print()
    random_plans(model, pm, 10 if args.quick else 40, per_step=False)
    random_plans(model, pm, 5 if args.quick else 12, per_step=True)
    random_side_walks(model, pm, 6 if args.quick else 40)


if __name__ == "__main__":
    main()
