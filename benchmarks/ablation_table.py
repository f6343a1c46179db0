"""The robustness ablation table from a sweep's ``results.csv``: falls per plan and roughness
with all controllers on and with each one off in turn, and, for each controller, a paired
comparison with "all on" over the same courses.

A course is one (plan, roughness, seed); switching a controller off changes nothing else, so
each column is paired with "all on". The paired test is the exact two-sided sign test
(McNemar's exact test) on the courses where exactly one of the two fell: under "no effect"
each such course is as likely to fall with the controller as without, so the number that
fall only without it is Binomial(n, 1/2).

Run after the sweep:
    hubowalk sweep sweeps/robustness_ablation_10mm.yaml -o robustness_ablation_10mm/
    python benchmarks/ablation_table.py robustness_ablation_10mm/results.csv
"""

from __future__ import annotations

import argparse
import csv
import math
from collections import defaultdict
from pathlib import Path

ALL_ON = "none"


def sign_test(only_off: int, only_on: int) -> float:
    """Two-sided exact sign test p-value for ``only_off`` against ``only_on`` discordant
    courses (the probability, with p = 1/2, of a split at least this uneven)."""
    n = only_off + only_on
    if n == 0:
        return 1.0
    k = min(only_off, only_on)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0 ** n
    return min(1.0, 2.0 * tail)


def load(path: Path) -> dict[tuple[str, float, str], dict[int, bool]]:
    """fell[(plan, roughness, disabled)][seed]; error rows are left out (and counted)."""
    fell: dict[tuple[str, float, str], dict[int, bool]] = defaultdict(dict)
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            if row.get("error"):
                continue
            key = (row["plan"], float(row["roughness"]), row["disabled"] or ALL_ON)
            fell[key][int(row["seed"])] = row["fell"] == "1"
    return fell


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path, help="a sweep's results.csv")
    args = ap.parse_args()
    fell = load(args.results)
    plans = list(dict.fromkeys(k[0] for k in fell))
    levels = sorted({k[1] for k in fell})
    sets = list(dict.fromkeys(k[2] for k in fell))
    if ALL_ON in sets:
        sets.remove(ALL_ON)
        sets.insert(0, ALL_ON)
    head = ["all on" if s == ALL_ON else f"no {s}" for s in sets]
    print("| plan | roughness | " + " | ".join(head) + " |")
    print("|---|---|" + "---|" * len(sets))
    totals = {s: [0, 0] for s in sets}
    pairs = {s: [0, 0] for s in sets}                 # [fell only off, fell only all on]
    for plan in plans:
        for level in levels:
            cells = []
            base = fell.get((plan, level, ALL_ON), {})
            for s in sets:
                runs = fell.get((plan, level, s), {})
                n, k = len(runs), sum(runs.values())
                totals[s][0] += k
                totals[s][1] += n
                cells.append(f"{k}/{n}")
                if s != ALL_ON:
                    for seed, f_off in runs.items():
                        if seed in base and f_off != base[seed]:
                            pairs[s][0 if f_off else 1] += 1
            print(f"| {plan} | {level * 1000:g} mm | " + " | ".join(cells) + " |")
    print("| all | | " + " | ".join(f"{k}/{n}" for k, n in totals.values()) + " |")
    print()
    print("| controller off | falls (all on) | courses that fall only with it off | only with "
          "it on | sign test p |")
    print("|---|---|---|---|---|")
    for s in sets[1:]:
        a, b = pairs[s]
        print(f"| {s} | {totals[s][0]} ({totals[ALL_ON][0]}) | {a} | {b} | "
              f"{sign_test(a, b):.2g} |")


if __name__ == "__main__":
    main()
