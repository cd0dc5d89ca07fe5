#!/usr/bin/env python3
"""The scaling benchmark's report: newton on one strand at growing edge counts (studies/scaling.json and
studies/scaling-200k.json), nested iteration from 64 edges.

Writes OUT/scaling.md and OUT/figures/newton-scaling.{png,pdf}: per stage and edge count the verdict,
the energy, the stationarity measure and its floor, the iterations summed over the nested levels, the
time, and the time per iteration per edge, time / sum over levels of (iterations x edges) -- the number
a cost linear in the size keeps constant. The log-log slope of the time per iteration (time divided by
the iterations' share of the finest level, edge_iterations / edges) against the edge count, from 2000
edges up, is the benchmark's linearity figure (target <= 1.1).

  python3 studies/figures/scaling.py OUT STUDY_DIR [STUDY_DIR ...]
"""
import csv
import math
import os
import sys

STAGES = ["elastica", "twisted"]


def rows_of(dirs):
    rows = []
    for d in dirs:
        with open(os.path.join(d, "runs.csv"), newline="") as f:
            rows += list(csv.DictReader(f))
    return rows


def slope(points):
    """Least-squares slope of log y against log x."""
    xs = [math.log(x) for x, _ in points]
    ys = [math.log(y) for _, y in points]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx > 0 else float("nan")


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    out, dirs = argv[1], argv[2:]
    rows = rows_of(dirs)
    lines = ["# Scaling of newton on one strand", "",
             "Strand 1 of the case study alone (6 m over 3.9 m, 45 degrees of end twist), newton with nested "
             "iteration from 64 edges (`iss solve --nested 64`), reference frames in edge-vector unknowns above "
             "1000 edges. Iterations and times are summed over the nested levels; time per iteration per edge is "
             "the time over the sum of iterations x edges over the levels. Status is the workbench's verdict "
             "(docs/verdict.md). Produced by `bash scripts/run-scaling.sh`; times are medians of the study's "
             "repeats on the machine that ran it.", "",
             "| stage | edges | status | energy (J) | stationarity | its floor | iterations | time (s) | "
             "time per iteration per edge (s) |",
             "|---|---|---|---|---|---|---|---|---|"]
    figure = {}
    for st in STAGES:
        pts = sorted((int(r["edges"]), r) for r in rows if r["stage"] == st)
        per_iteration = []
        for e, r in pts:
            t, work = float(r["wall_time_s"]), float(r["edge_iterations"])
            tpe = t / work if work > 0 else float("nan")
            lines.append(f"| {st} | {e} | {r['status']} | {float(r['energy']):.10f} | {float(r['stationarity']):.2g} | "
                         f"{float(r['stationarity_floor']):.2g} | {r['iterations']} | {t:.4g} | {tpe:.3g} |")
            if work > 0:
                per_iteration.append((e, t / (work / e)))
        big = [p for p in per_iteration if p[0] >= 2000]
        if len(big) >= 2:
            s = slope(big)
            lines.append(f"| {st} | slope from 2000 edges | | | | | | | {s:.2f} (time per iteration against edges) |")
        figure[st] = per_iteration
    lines.append("")
    os.makedirs(os.path.join(out, "figures"), exist_ok=True)
    with open(os.path.join(out, "scaling.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("scaling.py: matplotlib missing, table only")
        return
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for st, pts in figure.items():
        if pts:
            ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o-", label=f"stage {st}")
    ax.set_xlabel("edges")
    ax.set_ylabel("wall time per Newton iteration (s)")
    ax.set_title("newton: one strand, nested iteration")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    for ext in ("png", "pdf"):
        fig.savefig(os.path.join(out, "figures", f"newton-scaling.{ext}"), dpi=150)
    print(f"wrote {os.path.join(out, 'scaling.md')} and figures/newton-scaling.png")


if __name__ == "__main__":
    main(sys.argv)
