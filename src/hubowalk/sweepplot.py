"""Figures of a sweep directory (``hubowalk plot DIR -o FIGURE``), from its summary.csv.

- success rate against roughness, one line per plan and disabled controller set, with the
  95 % Wilson interval of each point (runs and falls summed over the option grid);
- with an option grid: the success rate over its first two axes as a heat map (runs and falls
  summed over everything else), each cell labelled with its rate and its number of runs.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass

import numpy as np

from .errors import HubowalkError
from .sweep import GROUP_COLUMNS, SUMMARY, SUMMARY_COLUMNS, wilson


class SweepPlotError(HubowalkError):
    """The directory is not a sweep's, or its summary.csv is unreadable."""


@dataclass(frozen=True)
class SweepTable:
    """summary.csv: its rows (strings) and its option columns."""

    rows: tuple[dict[str, str], ...]
    options: tuple[str, ...]

    @property
    def axes(self) -> tuple[str, ...]:
        """The option columns that take more than one value: the grid's axes."""
        return tuple(c for c in self.options if len({r[c] for r in self.rows}) > 1)


def read_summary(directory: str) -> SweepTable:
    path = os.path.join(directory, SUMMARY)
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            reader = csv.DictReader(fh)
            rows = tuple(reader)
            header = tuple(reader.fieldnames or ())
    except FileNotFoundError:
        raise SweepPlotError(f"{directory}: no {SUMMARY} (not the directory of a hubowalk "
                             "sweep)") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise SweepPlotError(f"{path}: cannot read: {exc}") from None
    need = (*GROUP_COLUMNS, *(c for c in SUMMARY_COLUMNS if c != "fall_causes"))
    missing = [c for c in need if c not in header]
    if missing:
        raise SweepPlotError(f"{path}: no column {missing[0]!r}: not a sweep's summary")
    options = tuple(c for c in header if c not in need and c not in SUMMARY_COLUMNS
                    and c != "enabled")
    return SweepTable(rows, options)


def _counts(rows) -> tuple[int, int]:
    return sum(int(r["runs"]) for r in rows), sum(int(r["falls"]) for r in rows)


def _rate(runs: int, falls: int) -> float:
    return (runs - falls) / runs if runs else math.nan


def roughness_series(table: SweepTable) -> dict[tuple[str, str], list[tuple[float, int, int]]]:
    """(plan, disabled) -> [(roughness, runs, falls)] by roughness, summed over the options."""
    acc: dict[tuple[str, str], dict[float, list[int]]] = {}
    for r in table.rows:
        on = r.get("enabled", "none")      # a sweep with enable: (opt-in controllers on)
        off = r["disabled"] if on == "none" else f"{r['disabled']}, on: {on}"
        cell = acc.setdefault((r["plan"], off), {}).setdefault(
            float(r["roughness"]), [0, 0])
        cell[0] += int(r["runs"])
        cell[1] += int(r["falls"])
    return {k: [(x, n, f) for x, (n, f) in sorted(v.items())] for k, v in acc.items()}


def gain_grid(table: SweepTable) -> tuple[list[float], list[float], np.ndarray, np.ndarray]:
    """The success rate over the first two option axes (one axis: a single row):
    (x values, y values, rate (ny, nx), runs (ny, nx))."""
    xk = table.axes[0]
    yk = table.axes[1] if len(table.axes) > 1 else None
    xs = sorted({float(r[xk]) for r in table.rows})
    ys = sorted({float(r[yk]) for r in table.rows}) if yk else [math.nan]
    runs = np.zeros((len(ys), len(xs)), dtype=int)
    falls = np.zeros_like(runs)
    for r in table.rows:
        i = ys.index(float(r[yk])) if yk else 0
        j = xs.index(float(r[xk]))
        runs[i, j] += int(r["runs"])
        falls[i, j] += int(r["falls"])
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.where(runs > 0, (runs - falls) / np.maximum(runs, 1), np.nan)
    return xs, ys, rate, runs


def plot_sweep(directory: str, path: str, width: float = 10.0, height: float = 6.0,
               dpi: int = 100) -> str:
    """Draw the sweep in ``directory`` into ``path`` (.png, .svg or .pdf, written whole);
    returns what was drawn, in words."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .atomic import atomic_path

    table = read_summary(directory)
    if not table.rows:
        raise SweepPlotError(f"{directory}: the summary has no groups")
    series = roughness_series(table)
    grid = bool(table.axes)
    fig, axes = plt.subplots(1, 2 if grid else 1, figsize=(width, height), dpi=dpi,
                             squeeze=False)
    ax = axes[0, 0]
    levels = sorted({x for s in series.values() for x, _, _ in s})
    span = (max(levels) - min(levels)) if len(levels) > 1 else 0.01
    dx = 0.012 * span
    for k, ((plan, off), pts) in enumerate(series.items()):
        x = np.array([p[0] for p in pts]) + (k - (len(series) - 1) / 2) * dx
        rate = np.array([_rate(n, f) for _, n, f in pts])
        ci = np.array([wilson(n - f, n) for _, n, f in pts])
        err = np.vstack([rate - ci[:, 0], ci[:, 1] - rate])
        label = plan if off == "none" else f"{plan}, off: {off}"
        ax.errorbar(x * 1000.0, rate * 100.0, yerr=err * 100.0, marker="o", capsize=3,
                    label=label)
    ax.set_xlabel("roughness: largest bump or pit (mm)")
    ax.set_ylabel("success rate (%), 95 % Wilson interval")
    ax.set_ylim(-3, 103)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("success against roughness")
    what = f"success against roughness of {len(series)} plan and controller sets"
    if grid:
        xs, ys, rate, runs = gain_grid(table)
        hx = axes[0, 1]
        im = hx.imshow(rate * 100.0, origin="lower", cmap="RdYlGn", vmin=0.0, vmax=100.0,
                       aspect="auto")
        hx.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
        hx.set_xlabel(table.axes[0])
        if len(table.axes) > 1:
            hx.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
            hx.set_ylabel(table.axes[1])
        else:
            hx.set_yticks([])
        for i in range(len(ys)):
            for j in range(len(xs)):
                text = "-" if runs[i, j] == 0 else f"{rate[i, j] * 100:.0f} %\n{runs[i, j]} runs"
                hx.text(j, i, text, ha="center", va="center", fontsize=7)
        fig.colorbar(im, ax=hx, label="success rate (%)")
        hx.set_title("success over the option grid")
        what += f", and a heat map over {' x '.join(table.axes[:2])}"
    fig.tight_layout()
    ext = os.path.splitext(path)[1].lower()
    try:
        with atomic_path(path, suffix=ext) as tmp:
            fig.savefig(tmp, dpi=dpi)
    finally:
        plt.close(fig)
    return what
