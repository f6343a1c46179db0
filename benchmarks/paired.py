"""Two sweeps' results.csv paired course for course (plan, roughness, seed): falls in each,
the courses that fall only in one, and the exact sign test on those.

    python benchmarks/paired.py BASELINE/results.csv NEW/results.csv [--roughness 0.01]
        [--where COLUMN=VALUE ...]

A sweep with several controller sets or option values has several rows per course: name the
one to pair with ``--where`` (``--where disabled=none``: the default controllers' rows; it
applies to each file that has the column). A course found twice is an error, not a guess.
"""

from __future__ import annotations

import argparse
import csv
import sys

from ablation_table import sign_test

#: the columns of a results.csv that say which course a row is and how it went; any other
#: column (``disabled``, ``enabled``, an option's) tells runs of one course apart
COURSE_COLUMNS = ("plan", "seed", "roughness", "fell", "fall_time", "fall_cause", "distance",
                  "end_error", "max_tilt", "holds", "steps", "zmp_margin_p05", "sim_time",
                  "wall_s", "log", "error")


def load(path: str, roughness: float | None, where: dict[str, str] | None = None
         ) -> dict[tuple[str, float, int], bool]:
    """Whether each course (plan, roughness, seed) fell, from the rows that match ``where``
    (columns the file lacks are not filtered on). Exits with status 2 if a course is there
    twice."""
    out: dict[tuple[str, float, int], bool] = {}
    seen: dict[tuple[str, float, int], dict[str, str]] = {}
    for r in csv.DictReader(open(path)):
        if r.get("error"):
            continue
        if where and any(k in r and r[k] != v for k, v in where.items()):
            continue
        rough = float(r["roughness"])
        if roughness is not None and abs(rough - roughness) > 1e-9:
            continue
        key = (r["plan"], rough, int(r["seed"]))
        if key in out:
            differ = sorted(k for k in r if k not in COURSE_COLUMNS and r[k] != seen[key][k])
            print(f"{path}: course {key[0]} {key[1] * 1e3:g} mm seed {key[2]} is there more "
                  f"than once (its rows differ in {', '.join(differ) or 'nothing'}): choose "
                  "the rows with --where COLUMN=VALUE", file=sys.stderr)
            sys.exit(2)
        out[key], seen[key] = r["fell"] == "1", r
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("baseline")
    ap.add_argument("new")
    ap.add_argument("--roughness", type=float, default=None)
    ap.add_argument("--where", action="append", default=[], metavar="COLUMN=VALUE",
                    help="pair only the rows with this value (repeatable)")
    args = ap.parse_args(argv)
    where = {}
    for w in args.where:
        col, sep, val = w.partition("=")
        if not sep:
            ap.error(f"--where {w!r}: COLUMN=VALUE")
        where[col] = val
    a, b = load(args.baseline, args.roughness, where), load(args.new, args.roughness, where)
    keys = sorted(set(a) & set(b))
    print("| plan | roughness | courses | falls before | falls with | only before | only with |")
    print("|---|---|---|---|---|---|---|")
    tot = [0, 0, 0, 0, 0]
    for plan, rough in sorted({(k[0], k[1]) for k in keys}):
        ks = [k for k in keys if k[0] == plan and k[1] == rough]
        fa = sum(a[k] for k in ks)
        fb = sum(b[k] for k in ks)
        oa = sum(a[k] and not b[k] for k in ks)
        ob = sum(b[k] and not a[k] for k in ks)
        for i, v in enumerate((len(ks), fa, fb, oa, ob)):
            tot[i] += v
        print(f"| {plan} | {rough * 1e3:g} mm | {len(ks)} | {fa} | {fb} | {oa} | {ob} |")
    print(f"| all | | {tot[0]} | {tot[1]} | {tot[2]} | {tot[3]} | {tot[4]} |")
    print(f"\nsign test p = {sign_test(tot[3], tot[4]):.2g} ({tot[3]} courses fall only before, "
          f"{tot[4]} only with)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
