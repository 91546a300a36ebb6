#!/usr/bin/env python3
"""Plots columns of floc timeseries.csv files against time as one SVG (standard library only).

    python3 scripts/plot_timeseries.py OUT.svg COLUMN[,COLUMN...] LABEL=RUN_DIR [LABEL=RUN_DIR ...]

One panel per column, one line per run; e.g. the long runs of docs/stability.md:

    python3 scripts/plot_timeseries.py docs/stability/long-runs.svg \
        n_mean,rho_fluid_mean_rel,max_mach reference-like=runs/reflike default=runs/default
"""
import csv
import sys

COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"]
W, PANEL_H, LEFT, RIGHT, TOP, GAP = 760, 200, 80, 20, 30, 50


def read(run_dir, columns):
    with open(f"{run_dir}/timeseries.csv") as f:
        rows = list(csv.DictReader(f))
    t = [float(r["time_s"]) for r in rows]
    return t, {c: [float(r[c]) for r in rows] for c in columns}


def ticks(lo, hi, n=5):
    step = (hi - lo) / n if hi > lo else 1.0
    return [lo + k * step for k in range(n + 1)]


def main():
    out, columns, runs = sys.argv[1], sys.argv[2].split(","), [a.rsplit("=", 1) for a in sys.argv[3:]]
    data = [(label, *read(d, columns)) for label, d in runs]
    height = TOP + len(columns) * (PANEL_H + GAP) + 20
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{height}" font-family="sans-serif" font-size="12">',
           f'<rect width="{W}" height="{height}" fill="white"/>']
    t_max = max(max(t) for _, t, _ in data)
    for k, col in enumerate(columns):
        y0 = TOP + k * (PANEL_H + GAP)
        values = [v for _, _, cols in data for v in cols[col] if v == v]
        lo, hi = min(values), max(values)
        if hi == lo:
            hi = lo + 1.0
        x = lambda t: LEFT + (W - LEFT - RIGHT) * t / t_max
        y = lambda v: y0 + PANEL_H * (1 - (v - lo) / (hi - lo))
        svg.append(f'<rect x="{LEFT}" y="{y0}" width="{W - LEFT - RIGHT}" height="{PANEL_H}" fill="none" stroke="#444"/>')
        svg.append(f'<text x="{LEFT}" y="{y0 - 8}">{col}</text>')
        for v in ticks(lo, hi):
            svg.append(f'<text x="{LEFT - 6}" y="{y(v) + 4:.1f}" text-anchor="end">{v:.3g}</text>')
        for t in ticks(0.0, t_max):
            svg.append(f'<text x="{x(t):.1f}" y="{y0 + PANEL_H + 15}" text-anchor="middle">{t:.3g}</text>')
        for j, (label, t, cols) in enumerate(data):
            pts = " ".join(f"{x(a):.1f},{y(b):.1f}" for a, b in zip(t, cols[col]) if b == b)
            svg.append(f'<polyline points="{pts}" fill="none" stroke="{COLOURS[j % len(COLOURS)]}" stroke-width="1.2"/>')
            if k == 0:
                svg.append(f'<text x="{LEFT + 300}" y="{y0 + PANEL_H - 30 + 14 * j}" fill="{COLOURS[j % len(COLOURS)]}">{label}</text>')
    svg.append(f'<text x="{W / 2}" y="{height - 4}" text-anchor="middle">time (s)</text></svg>')
    with open(out, "w") as f:
        f.write("\n".join(svg) + "\n")


if __name__ == "__main__":
    main()
