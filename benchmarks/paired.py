"""Two sweeps' results.csv paired course for course (plan, roughness, seed): falls in each,
the courses that fall only in one, and the exact sign test on those.

    python benchmarks/paired.py BASELINE/results.csv NEW/results.csv [--roughness 0.01]
"""

from __future__ import annotations

import argparse
import csv
import sys

from ablation_table import sign_test


def load(path: str, roughness: float | None) -> dict[tuple[str, float, int], bool]:
    out = {}
    for r in csv.DictReader(open(path)):
        if r.get("error"):
            continue
        rough = float(r["roughness"])
        if roughness is not None and abs(rough - roughness) > 1e-9:
            continue
        out[(r["plan"], rough, int(r["seed"]))] = r["fell"] == "1"
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("baseline")
    ap.add_argument("new")
    ap.add_argument("--roughness", type=float, default=None)
    args = ap.parse_args(argv)
    a, b = load(args.baseline, args.roughness), load(args.new, args.roughness)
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
