"""How swing feet meet boxes on seeded courses: where on the sole, when, how high the foot was.

For the runs of a sweep's ``results.csv`` (filtered by ``--plan``, ``--roughness``, ``--fell``)
this reruns each course (the default controllers, or ``--disable`` / ``--enable``) with a probe
on the landing scheduler: every control tick of every swing (the schedule's swing leg, lifted,
not yet landed) it reads MuJoCo's contacts of that foot's sole geoms, and keeps for each swing
the first contact after the foot left the ground (its F/T under the lift-off force):

- the swing's phase ``u`` (schedule time, 0 at lift-off, 1 at the planned landing), and where
  the foot lifted (the phase at which its force first fell under the lift-off force);
- what it met: a ``bump`` box, a ``pit`` box's floor, or the floor (``floor``, a ground tile);
  a bump is the course's trip box when it lies off the landing's sole (``trip box``);
- where on the sole (the contact point in the foot's frame, about the ankle point): ``toe``
  (within 30 mm of the front edge), ``heel`` (within 30 mm of the back edge), ``side``,
  ``middle``;
- the ankle's height above the floor against its reference (mm), the foot's and torso's
  pitch (deg, + nose down), the plan's ``lift``;
- whether it became a ``swing_contact`` (a trip: over the contact force before 60 %) or an
  ``early_touch_down`` (a bump landing), and the run's fall (time, cause, direction).

Usage::

    python benchmarks/trip_anatomy.py /work/s4/final_all_on/results.csv --plan fast_walk \
        --roughness 0.015 --fell 1
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from collections import Counter
from pathlib import Path

from hubowalk.landing import ANKLE_CHANNEL

ROOT = Path(__file__).resolve().parent.parent
FIRST = ("t", "u", "what", "x", "y", "ankle_mm", "ref_mm", "foot_pitch", "torso_pitch",
         "torso_roll", "fz")
PLANS = {"forward_walk", "marking_time", "side_step", "turning", "fast_walk"}


class Probe:
    """Wraps a run's landing scheduler; see the module doc."""

    def __init__(self, sim) -> None:
        import mujoco

        m = sim.mj
        self.sim = sim
        self.kind = {}
        for g in range(m.ngeom):
            if m.geom_bodyid[g] != 0:
                continue
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
            self.kind[g] = ("bump" if name.startswith("bump") else
                            "pit" if name.startswith("pit") else "floor")
        self.bumps = [b for b in sim.terrain if b.height > 0]
        self.swings: dict[int, dict] = {}
        self.series: list[tuple[float, float, float]] = []    # (t, roll, pitch)

    def tick(self, sch, d, reading, r) -> None:
        self.series.append((reading.time, reading.roll, reading.pitch))
        s, k = sch.swing, sch.step
        if s is None or k < sch.checked or k < 0:
            return
        rec = sch.gen.records[k]
        u = (sch.t_sched - rec.t1) / (rec.t2 - rec.t1)
        c_ = ANKLE_CHANNEL[s]
        sw = self.swings.get(k)
        if sw is None:
            sw = self.swings[k] = {"side": s, "lift": rec.step.lift, "u_lift": None,
                                   "first": None, "trip": False, "early": False,
                                   "landing": rec.landing, "free": 0,
                                   "trip_box": self._trip_box(r[c_], r[c_ + 1], rec),
                                   "hit_trip_box": False}
        if sw["u_lift"] is None and sch.lifted[s] == k:
            sw["u_lift"] = u
        if sch.tripped[s] == k:
            sw["trip"] = True
        if sch.early[s] is not None:
            sw["early"] = True
        if sw["u_lift"] is None:
            return
        geoms = self.sim.sensors.sole_geoms[s]
        body = self.sim.sensors.ankle_body[s]
        touched = False
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            other = g2 if g1 in geoms else (g1 if g2 in geoms else None)
            if other is None or other not in self.kind or c.dist > 0.0:
                continue
            touched = True
            if other == sw["trip_box"]:
                sw["hit_trip_box"] = True
            # the first contact once the sole has been clear of everything for 20 ms
            if sw["free"] < 2 or sw["first"] is not None:
                continue
            R = d.xmat[body].reshape(3, 3)
            p = R.T @ (c.pos - d.xpos[body])          # (3,) the foot's frame
            what = self.kind[other]
            if what == "bump":
                what = "trip box" if other == sw["trip_box"] else (
                    "other box" if self._off_landing(other, rec) else "landing box")
            pitch = math.degrees(math.asin(max(-1.0, min(1.0, -R[2, 0]))))
            sw["first"] = {
                "t": float(d.time), "u": u, "what": what, "x": float(p[0]), "y": float(p[1]),
                "ankle_mm": 1000 * (float(d.xpos[body][2]) - sch.ankle_height),
                "ref_mm": 1000 * (r[ANKLE_CHANNEL[s] + 2] - sch.ankle_height),
                "foot_pitch": pitch, "torso_pitch": math.degrees(reading.pitch),
                "torso_roll": math.degrees(reading.roll), "fz": reading.wrench[s][2]}
        sw["free"] = 0 if touched else sw["free"] + 1

    def height(self, g: int) -> float:
        return 2.0 * float(self.sim.mj.geom_size[g][2])

    def _trip_box(self, x0: float, y0: float, rec) -> int | None:
        """The geom of the course's trip box of this swing (a bump centred on the sole's
        path halfway from ``(x0, y0)``, where it lifts, to its landing), or None."""
        from hubowalk.simscene import SOLE_BACK, SOLE_FRONT
        m = self.sim.mj
        x, y, yaw = rec.landing
        mx = 0.5 * (x0 + x) + math.cos(yaw) * 0.5 * (SOLE_FRONT - SOLE_BACK)
        my = 0.5 * (y0 + y) + math.sin(yaw) * 0.5 * (SOLE_FRONT - SOLE_BACK)
        for g, kind in self.kind.items():
            if kind == "bump" and math.hypot(m.geom_pos[g][0] - mx, m.geom_pos[g][1] - my) \
                    < 0.005:
                return g
        return None

    def _off_landing(self, g: int, rec) -> bool:
        """The box of geom ``g`` lies off the landing's sole: the course's trip box."""
        from hubowalk.simscene import SOLE_BACK, SOLE_FRONT, SOLE_WIDTH
        m = self.sim.mj
        bx, by = m.geom_pos[g][:2]
        hx, hy = m.geom_size[g][:2]
        x, y, yaw = rec.landing
        c, s_ = math.cos(yaw), math.sin(yaw)
        for a in (-SOLE_BACK, SOLE_FRONT):
            for b in (-0.5 * SOLE_WIDTH, 0.5 * SOLE_WIDTH):
                px, py = x + c * a - s_ * b, y + s_ * a + c * b
                if abs(px - bx) < hx and abs(py - by) < hy:
                    return False
        return True


def where_on_sole(x: float, y: float) -> str:
    from hubowalk.simscene import SOLE_BACK, SOLE_FRONT
    if x > SOLE_FRONT - 0.03:
        return "toe"
    if x < -SOLE_BACK + 0.03:
        return "heel"
    return "middle" if abs(y) < 0.04 else "side"


def _stats(name: str, v: list) -> str:
    v = sorted(x for x in v if x is not None and x == x)
    if not v:
        return f"{name}: -"
    return (f"{name}: median {v[len(v) // 2]:.3g} (quartiles {v[len(v) // 4]:.3g}, "
            f"{v[3 * len(v) // 4]:.3g}; {v[0]:.3g} .. {v[-1]:.3g})")


def summarize(out: list[dict]) -> None:
    swings = len(out)
    boxes = [o for o in out if o["trip_box_mm"] is not None]
    hit = [o for o in boxes if o["hit_trip_box"]]
    print(f"swings {swings}; over a trip box {len(boxes)}, its box touched {len(hit)}")
    print("  " + _stats("trip box height (mm), touched", [o["trip_box_mm"] for o in hit]))
    print("  " + _stats("trip box height (mm), cleared",
                        [o["trip_box_mm"] for o in boxes if not o["hit_trip_box"]]))
    first = [o for o in out if o["what"] is not None and o["u"] < 0.9]
    print(f"first contacts after 20 ms clear, before 90 % of the swing: {len(first)}")
    print("  by what:", dict(Counter(o["what"] for o in first).most_common()))
    for what in ("trip box", "floor", "landing box", "other box", "pit"):
        sel = [o for o in first if o["what"] == what]
        if not sel:
            continue
        print(f"  {what} ({len(sel)}): by where", dict(Counter(o["where"] for o in sel)),
              f"trip event {sum(o['trip'] for o in sel)}, early touch-down "
              f"{sum(o['early'] for o in sel)}, fall within 3 s "
              f"{sum(o['fell'] and o['fall_t'] - o['t'] < 3.0 for o in sel)}")
        for name, key in (("phase u", "u"), ("lift-off phase", "u_lift"),
                          ("ankle above floor (mm)", "ankle_mm"),
                          ("its reference (mm)", "ref_mm"), ("foot pitch (deg, + toe down)",
                                                             "foot_pitch"),
                          ("torso pitch (deg)", "torso_pitch"), ("torso roll (deg)", "torso_roll"),
                          ("torso pitch +0.3 s", "pitch_03"), ("torso pitch +0.6 s", "pitch_06"),
                          ("swing F/T fz (N)", "fz"), ("plan lift (mm)", "lift_mm")):
            print("    " + _stats(name, [o[key] for o in sel]))


def run(plan_name: str, seed: int, rough: float, disable, enable):
    from hubowalk.landing import LandingScheduler
    from hubowalk.model import RobotModel
    from hubowalk.plan import load_plan
    from hubowalk.simulate import SimOptions, Simulator

    plan = load_plan(ROOT / "plans" / f"{plan_name}.yaml")
    sim = Simulator(plan, RobotModel.load(), SimOptions(
        seed=seed, roughness=rough, disable=frozenset(disable), enable=frozenset(enable)))
    probe = Probe(sim)
    orig = LandingScheduler.update

    def update(self, d, reading, ref):
        r = orig(self, d, reading, ref)
        probe.tick(self, d, reading, r)
        return r

    LandingScheduler.update = update          # type: ignore[method-assign]
    try:
        res = sim.run(log="none")
    finally:
        LandingScheduler.update = orig        # type: ignore[method-assign]
    fall = next((e for e in res.events if e.kind == "fall"), None)
    return res, probe, fall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results")
    ap.add_argument("--plan", default=None)
    ap.add_argument("--roughness", type=float, default=None)
    ap.add_argument("--fell", type=int, default=None, help="1: falls only, 0: no falls")
    ap.add_argument("--cause", default=None, help="only falls whose cause starts so")
    ap.add_argument("--limit", type=int, default=0)
    ap.add_argument("--disable", nargs="*", default=[])
    ap.add_argument("--enable", nargs="*", default=[])
    ap.add_argument("--csv", default=None, help="write one row per swing contact here")
    a = ap.parse_args()
    rows = []
    for r in csv.DictReader(open(a.results)):
        if r.get("error") or r["plan"] not in PLANS:
            continue
        if a.plan and r["plan"] != a.plan:
            continue
        if a.roughness is not None and abs(float(r["roughness"]) - a.roughness) > 1e-9:
            continue
        if r.get("disabled", "none") not in ("none", ""):
            continue
        if a.fell is not None and int(r["fell"]) != a.fell:
            continue
        if a.cause and not r["fall_cause"].startswith(a.cause):
            continue
        rows.append(r)
    if a.limit:
        rows = rows[:a.limit]
    out = []
    cause_of = Counter()
    for r in rows:
        res, probe, fall = run(r["plan"], int(r["seed"]), float(r["roughness"]), a.disable,
                               a.enable)
        cause = fall.detail.split(";")[0] if fall else ""
        cause_of[cause.split(":")[0] if fall else "no fall"] += 1
        fall_step = fall.step if fall else None
        for k, sw in sorted(probe.swings.items()):
            f = sw["first"] or {}
            # the torso's roll and pitch 0.3 s and 0.6 s after the contact
            after = {}
            for dt_ in (0.3, 0.6):
                near = [x for x in probe.series if x[0] >= f.get("t", math.inf) + dt_]
                after[dt_] = (math.degrees(near[0][1]), math.degrees(near[0][2])) if near \
                    else (math.nan, math.nan)
            out.append({"plan": r["plan"], "seed": r["seed"], "roughness": r["roughness"],
                        "step": k, "side": sw["side"], "lift_mm": 1000 * sw["lift"],
                        "u_lift": sw["u_lift"],
                        "trip_box_mm": (1000 * probe.height(sw["trip_box"])
                                        if sw["trip_box"] is not None else None),
                        "hit_trip_box": sw["hit_trip_box"],
                        **{key: f.get(key) for key in FIRST},
                        "where": where_on_sole(f["x"], f["y"]) if f else None,
                        "trip": sw["trip"], "early": sw["early"],
                        "fell": bool(fall), "fall_step": fall_step,
                        "fall_t": fall.t if fall else math.nan, "fall": cause,
                        "roll_03": after[0.3][0], "pitch_03": after[0.3][1],
                        "roll_06": after[0.6][0], "pitch_06": after[0.6][1]})
        print(f"{r['plan']} seed {r['seed']} {float(r['roughness']) * 1000:.0f} mm: "
              f"{cause or 'no fall'}", file=sys.stderr)
    if a.csv:
        with open(a.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(out[0]) if out else ["plan"])
            w.writeheader()
            w.writerows(out)
    print(f"runs: {len(rows)}; outcome: {dict(cause_of)}")
    summarize(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
