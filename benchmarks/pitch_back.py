"""The anatomy of the pitched-back falls: when the DCM leaves the support backward, what the
feet stand on, which controller is at its limit, and whether the steps that follow could
have caught the body.

For every fall in a sweep's ``results.csv`` whose direction is "pitched back" (the plans
and roughness levels asked), the run is simulated again (the same plan, seed, roughness
and controllers: a deterministic function of them) with a probe that reads, every control
tick, what the robot's own sensors and the physics know:

- the CoM ``c`` (MuJoCo's ``subtree_com`` of the root) and its velocity (finite difference
  over a tick, 20 ms filter), the DCM ``xi = c + c' / omega`` with ``omega = sqrt(g / z)``,
  ``z`` the CoM's height above the loaded soles (Englsberger et al. 2011, eq. 10);
- each loaded foot's heel and toe in the walking direction (the mean heading of the loaded
  feet), its CoP from the F/T sensor (foot frame) and its sole's pitch (inclinometer);
- the torso attitude's pitch offset against its clip, the ankle pitch moment against the
  damping controller's 25 N m saturation.

Per fall it reports: ``t_out`` the time the DCM went behind the rearmost loaded heel for the
last time before the fall (and stayed there), the support then (single or double, on the
heel edge?), the soles' pitch, the share of the time from ``t_out`` to the fall at a clip,
and each touch-down after ``t_out``: where the new foot's heel was against the DCM (a step
catches the body only if the DCM is in front of its heel).

Usage::

    python benchmarks/pitch_back.py /work/s5/tune_base/results.csv --plans forward_walk \\
        turning fast_walk --roughness 0.01 0.015 [--limit N] [--csv OUT.csv]
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import statistics
import sys

from hubowalk.simulate import SimOptions, Simulator
from hubowalk.sweep import _plan

G = 9.81
TILT = math.sin(math.radians(3.0))
PLANS_DIR = os.path.join(os.path.dirname(__file__), "..", "plans")


def ground(bumps, x: float, y: float) -> float:
    """The course's height at a point (m): the highest bump over it, else the deepest pit,
    else the floor."""
    h = 0.0
    for b in bumps:
        if abs(x - b.x) < 0.5 * b.length and abs(y - b.y) < 0.5 * b.width:
            h = b.height if b.height > 0 else (min(h, b.height) if h <= 0 else h)
    return h


class Probe:
    """An ankle-stage pseudo-controller that runs last and only reads."""

    name = "probe"
    stage = "ankle"

    def __init__(self, sim: Simulator, ctrls: dict) -> None:
        self.sim, self.ctrls = sim, ctrls
        self.rows: list[tuple] = []
        self.soles = sim._soles()
        self.prev = None
        self.v = [0.0, 0.0]
        self.ah = sim.config.ankle_height

    def reset(self) -> None:
        self.rows.clear()
        self.prev = None

    def update(self, tick) -> None:
        d, r, sch = tick.d, tick.reading, tick.schedule
        com = d.subtree_com[1].tolist()
        if self.prev is not None:
            a = tick.dt / (0.02 + tick.dt)
            for k in range(2):
                self.v[k] += a * ((com[k] - self.prev[k]) / tick.dt - self.v[k])
        self.prev = com
        feet = []
        tot = 0.0
        hx = hy = 0.0
        zs = 0.0
        for s in ("left", "right"):
            fx, fy, fz, tx, ty, _ = r.wrench[s]
            if fz < 0.1 * G * self.sim.model.mass:
                continue
            R = d.site_xmat[self.sim.sensors.ft_site[s]].tolist()
            dd = self.sim.sensors.ft_depth[s]
            px = (-ty - fx * dd) / fz
            an = r.ankle[s]
            feet.append((s, fz, px, R[6], R[0], R[3], an[0], an[1], an[2], ty))
            hx += fz * R[0]
            hy += fz * R[3]
            zs += fz * an[2]
            tot += fz
        row = dict(t=r.time, step=sch.step, swing=sch.swing, rest=sch.at_rest,
                   hold=sch.holding, pitch=r.pitch, roll=r.roll, feet=feet)
        if tot > 0.0:
            n = math.hypot(hx, hy)
            hx, hy = hx / n, hy / n
            z = com[2] - (zs / tot - self.ah)
            om = math.sqrt(G / max(z, 0.1))
            xi = (com[0] + self.v[0] / om, com[1] + self.v[1] / om)
            heels = []
            for s, _, _, _, c, s_, ax, ay, _, _ in feet:
                back, front = self.soles[s][0], self.soles[s][1]
                # the heel's and the toe's point along the heading (the foot's own x)
                heel = (ax + c * back) * hx + (ay + s_ * back) * hy
                toe = (ax + c * front) * hx + (ay + s_ * front) * hy
                heels.append((heel, toe))
            rear = min(h for h, _ in heels)
            xih = xi[0] * hx + xi[1] * hy
            row.update(xi_back=xih - rear, com_back=com[0] * hx + com[1] * hy - rear,
                       xi=xi, heading=(hx, hy))
        att = self.ctrls["torso_attitude"].ankles
        lim = self.sim.options.attitude_gains.limit
        row["att_sat"] = any(abs(att[s].pitch) >= lim - 1e-6 and att[s].active
                             for s in ("left", "right"))
        row["att"] = {s: att[s].pitch for s in ("left", "right")}
        sat = self.sim.options.damping_gains.saturation
        row["damp_sat"] = any(abs(f[9]) > sat for f in feet)
        row["dcm_dx"] = self.ctrls["dcm"].dcm.dx
        sup = self.ctrls["support"]
        row["edge"] = any(f.edge for f in sup.feet.values())
        # a loaded sole toe-up on an edge with its CoP past the heel gate: the heel gain's ticks
        row["heel"] = any(sup.feet[f[0]].edge and f[3] > sup.g.tilt and
                          sup.feet[f[0]].px > sup.feet[f[0]].sole[0] + sup.g.heel_inside
                          for f in feet)
        e = self.ctrls["dcm"].dcm.error.xi
        hx_, hy_ = row.get("heading", (1.0, 0.0))
        row["xi_err"] = e[0] * hx_ + e[1] * hy_
        self.rows.append(row)


class ProbedSimulator(Simulator):
    def controllers(self):
        c = super().controllers()
        self.probe = Probe(self, c)
        c["probe"] = self.probe
        return c


def run(plan_name: str, seed: int, rough: float, disable=frozenset()):
    path = os.path.abspath(os.path.join(PLANS_DIR, plan_name + ".yaml"))
    with open(path) as f:
        text = f.read()
    plan, model, _ = _plan(path, text)
    sim = ProbedSimulator(plan, model, SimOptions(seed=seed, roughness=rough,
                                                  disable=frozenset(disable)))
    res = sim.run(log="none")
    return sim, res


def anatomy(sim, res) -> dict:
    rows = sim.probe.rows
    t_fall = rows[-1]["t"]
    # the last time the DCM went behind the rearmost loaded heel and stayed (no foot: gap)
    k_out = None
    for k in range(len(rows) - 1, -1, -1):
        xb = rows[k].get("xi_back")
        if xb is None:
            continue
        if xb >= 0.0:
            k_out = k + 1
            break
    if k_out is None or k_out >= len(rows):
        k_out = len(rows) - 1
    ro = rows[k_out]
    # when the torso last pitched back through 2 and 5 deg
    def last_above(th):
        for k in range(len(rows) - 1, -1, -1):
            if rows[k]["pitch"] > -th:
                return rows[k]["t"]
        return rows[0]["t"]
    t2, t5 = last_above(math.radians(2)), last_above(math.radians(5))
    # the onset: the last tick before the fall with no loaded sole pitched toe-up > 3 deg
    k_tilt = 0
    for k in range(len(rows) - 1, -1, -1):
        if rows[k]["feet"] and all(f[3] < TILT for f in rows[k]["feet"]):
            k_tilt = k + 1
            break
    k_tilt = min(k_tilt, len(rows) - 1)
    rt = rows[k_tilt]
    hx, hy = rt.get("heading", (1.0, 0.0))
    # the loaded feet's heights: the front one (along the heading) minus the rear one
    if len(rt["feet"]) == 2:
        a_, b_ = rt["feet"]
        pa, pb = a_[6] * hx + a_[7] * hy, b_[6] * hx + b_[7] * hy
        rise = (a_[8] - b_[8]) if pa > pb else (b_[8] - a_[8])
    else:
        rise = math.nan
    win = rows[k_out:]
    win_pre = [r for r in rows if ro["t"] - 0.5 <= r["t"] < ro["t"]]
    def share(rs, key):
        return sum(1 for r in rs if r[key]) / len(rs) if rs else math.nan
    feet = ro["feet"]
    on_heel = [f for f in feet if f[2] < sim.probe.soles[f[0]][0] + 0.012]
    # touch-downs after t_out: a foot loaded that was not in the previous tick
    tds = []
    for a, b in zip(rows[k_out - 1:], rows[k_out:]):
        was = {f[0] for f in a["feet"]}
        for f in b["feet"]:
            if f[0] not in was and "xi" in b:
                s, _, _, _, c, s_, ax, ay, _, _ = f
                hx, hy = b["heading"]
                back = sim.probe.soles[s][0]
                heel = (ax + c * back) * hx + (ay + s_ * back) * hy
                tds.append((b["t"], s, b["xi"][0] * hx + b["xi"][1] * hy - heel))
    # the tilted foot: the ground under its heel and its toe (the course), the DCM from its CoP
    tilted = [f for f in rt["feet"] if f[3] >= TILT] or rt["feet"] or \
        [f for r in rows[k_tilt:] for f in r["feet"]][:1]
    f = max(tilted, key=lambda f: f[3])
    s, fz, px, sx, c, s_, ax, ay, az, ty = f
    back, front = sim.probe.soles[s][0], sim.probe.soles[s][1]
    g_heel = ground(sim.terrain, ax + c * back, ay + s_ * back)
    g_toe = ground(sim.terrain, ax + c * front, ay + s_ * front)
    g_cop = ground(sim.terrain, ax + c * px, ay + s_ * px)
    xi_cop = math.nan
    if "xi" in rt:
        xi_cop = (rt["xi"][0] - (ax + c * px)) * hx + (rt["xi"][1] - (ay + s_ * px)) * hy
    return dict(t_tilt=t_fall - rt["t"], g_heel=g_heel, g_toe=g_toe, g_cop=g_cop,
                xi_cop=xi_cop, xi_err=rt["xi_err"], xi_tilt=rt.get("xi_back", math.nan),
                com_tilt=rt.get("com_back", math.nan), single_tilt=len(rt["feet"]) == 1,
                cop_tilt=[f[2] - sim.probe.soles[f[0]][0] for f in rt["feet"]],
                torso_tilt=math.degrees(rt["pitch"]), rise=rise, step_tilt=rt["step"],
                att_tilt=max(abs(v) for v in rt["att"].values()),
                t_fall=t_fall, t_out=ro["t"], lead=t_fall - ro["t"], t2=t_fall - t2,
                t5=t_fall - t5, step=ro["step"], single=len(feet) == 1,
                swing=ro["swing"], hold=ro["hold"], on_heel=len(on_heel), n_feet=len(feet),
                sole_pitch=[math.degrees(math.asin(max(-1, min(1, f[3])))) for f in feet],
                torso_pitch=math.degrees(ro["pitch"]),
                xi_back_min=min((r.get("xi_back", 0.0) for r in win), default=math.nan),
                att_sat=share(win, "att_sat"), damp_sat=share(win, "damp_sat"),
                att_sat_pre=share(win_pre, "att_sat"), damp_sat_pre=share(win_pre, "damp_sat"),
                tds=tds, dcm_dx=ro["dcm_dx"])


def flat() -> int:
    """Every shipped plan on a flat floor: ticks with a loaded sole on an edge (support)."""
    for name in sorted(os.listdir(PLANS_DIR)):
        if not name.endswith(".yaml"):
            continue
        path = os.path.abspath(os.path.join(PLANS_DIR, name))
        with open(path) as f:
            plan, model, _ = _plan(path, f.read())
        sim = ProbedSimulator(plan, model, SimOptions(roughness=0.0))
        res = sim.run(log="none")
        feet = sim.probe.ctrls["support"].feet
        n = sum(1 for r in sim.probe.rows if r["edge"])
        h = sum(1 for r in sim.probe.rows if r["heel"])
        print(f"{name:28s} fell={int(res.fell)} ticks={len(sim.probe.rows)} "
              f"on an edge: {n}, toe-up past the heel gate: {h} (feet now: "
              f"{[f.edge for f in feet.values()]})", flush=True)
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results")
    ap.add_argument("--plans", nargs="+", default=["forward_walk", "turning", "fast_walk"])
    ap.add_argument("--roughness", nargs="+", default=["0.01", "0.015"])
    ap.add_argument("--limit", type=int, default=0)
    ap.add_argument("--direction", default="pitched back")
    ap.add_argument("--flat", action="store_true",
                    help="instead: every shipped plan on a flat floor, the ticks where the "
                    "support controller counts a loaded sole as on an edge (the only ticks "
                    "its gains, the heel gain too, act on)")
    args = ap.parse_args()
    if args.flat:
        return flat()
    todo = []
    with open(args.results) as f:
        for r in csv.DictReader(f):
            if r["fell"] == "1" and r["plan"] in args.plans and r["roughness"] in \
                    args.roughness and args.direction in r["fall_cause"] and not r["error"]:
                todo.append((r["plan"], int(r["seed"]), float(r["roughness"])))
    if args.limit:
        todo = todo[:args.limit]
    out = []
    for plan, seed, rough in todo:
        sim, res = run(plan, seed, rough)
        if not res.fell:
            print(f"{plan} {seed} {rough}: did not fall on this code", file=sys.stderr)
            continue
        a = anatomy(sim, res)
        a.update(plan=plan, seed=seed, rough=rough)
        out.append(a)
        print(f"   onset -{a['t_tilt']:.2f}s step {a['step_tilt']} "
              f"{'SS' if a['single_tilt'] else 'DS'} xi-heel {a['xi_tilt'] * 1000:+.0f} mm "
              f"com-heel {a['com_tilt'] * 1000:+.0f} cop-from-heel "
              f"{','.join(f'{c * 1000:.0f}' for c in a['cop_tilt'])} torso "
              f"{a['torso_tilt']:+.1f} att {a['att_tilt']:.3f} front-rise {a['rise'] * 1000:+.1f} "
              f"ground heel/cop/toe {a['g_heel'] * 1000:+.0f}/{a['g_cop'] * 1000:+.0f}/"
              f"{a['g_toe'] * 1000:+.0f} xi-cop {a['xi_cop'] * 1000:+.0f} xi-err "
              f"{a['xi_err'] * 1000:+.0f}")
        tds = " ".join(f"{t:.2f}{s[0]}:{m * 1000:+.0f}" for t, s, m in a["tds"])
        print(f"{plan:12s} {seed:3d} {rough * 1000:3.0f}mm fall {a['t_fall']:6.2f} out "
              f"-{a['lead']:.2f}s (pitch<-2 -{a['t2']:.2f} <-5 -{a['t5']:.2f}) step {a['step']:2d}"
              f" {'SS' if a['single'] else 'DS'} swing={a['swing']} hold={int(a['hold'])} "
              f"heel {a['on_heel']}/{a['n_feet']} sole "
              f"{','.join(f'{p:+.1f}' for p in a['sole_pitch'])} torso {a['torso_pitch']:+.1f} "
              f"att {a['att_sat_pre']:.2f}/{a['att_sat']:.2f} damp {a['damp_sat_pre']:.2f}/"
              f"{a['damp_sat']:.2f} dcm_dx {a['dcm_dx'] * 1000:+.0f} td[{tds}]", flush=True)
    if not out:
        return 0
    print(f"\n{len(out)} falls")
    med = statistics.median
    print(f"lead time DCM-behind-heel to fall: median {med(a['lead'] for a in out):.2f} s, "
          f"quartiles {statistics.quantiles([a['lead'] for a in out], n=4)}")
    print(f"torso pitch < -2 deg before fall: median {med(a['t2'] for a in out):.2f} s; "
          f"< -5 deg: {med(a['t5'] for a in out):.2f} s")
    print(f"single support at t_out: {sum(a['single'] for a in out)}; hold: "
          f"{sum(a['hold'] for a in out)}; a loaded CoP on its heel edge: "
          f"{sum(a['on_heel'] > 0 for a in out)}")
    print(f"torso attitude at its clip, 0.5 s before / after t_out: "
          f"{med(a['att_sat_pre'] for a in out):.2f} / {med(a['att_sat'] for a in out):.2f}")
    print(f"damping moment past 25 N m, 0.5 s before / after: "
          f"{med(a['damp_sat_pre'] for a in out):.2f} / {med(a['damp_sat'] for a in out):.2f}")
    print(f"onset (a loaded sole toe-up past 3 deg, for good) before the fall: median "
          f"{med(a['t_tilt'] for a in out):.2f} s; single support then "
          f"{sum(a['single_tilt'] for a in out)}; DCM from the rear heel then: median "
          f"{med(a['xi_tilt'] for a in out) * 1000:+.0f} mm, quartiles "
          f"{[round(q * 1000) for q in statistics.quantiles([a['xi_tilt'] for a in out], n=4)]}"
          f"; torso pitch median {med(a['torso_tilt'] for a in out):+.1f} deg")
    kinds = {"heel lower than toe": 0, "toe lower than heel": 0, "level": 0}
    for a in out:
        d_ = a["g_toe"] - a["g_heel"]
        kinds["heel lower than toe" if d_ > 1e-3 else ("toe lower than heel" if d_ < -1e-3
                                                       else "level")] += 1
    print(f"the tilted sole's ground at onset: {kinds}; DCM from its CoP: median "
          f"{med(a['xi_cop'] for a in out) * 1000:+.0f} mm (behind it: "
          f"{sum(a['xi_cop'] < 0 for a in out)}); the DCM error against the plan then: median "
          f"{med(a['xi_err'] for a in out) * 1000:+.0f} mm (backward: "
          f"{sum(a['xi_err'] < 0 for a in out)})")
    rs = [a['rise'] for a in out if not math.isnan(a['rise'])]
    if rs:
        print(f"double support at onset: the front foot's ankle above the rear's, median "
              f"{med(rs) * 1000:+.1f} mm ({sum(r > 0.003 for r in rs)} of {len(rs)} > 3 mm)")
    n_td = sum(len(a["tds"]) for a in out)
    n_catch = sum(1 for a in out for t in a["tds"] if t[2] > 0)
    print(f"touch-downs after t_out: {n_td} in {len(out)} falls, "
          f"falls with none: {sum(1 for a in out if not a['tds'])}; with the DCM in front "
          f"of the new heel: {n_catch}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
