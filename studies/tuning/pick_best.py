#!/usr/bin/env python3
"""Pick each back-end's best configuration from the tuning study (studies/tuning.json).

Rule, per back-end (the `solver` column of runs.csv), over every configuration (label) of it:
  1. the largest share of stages converged (the workbench's verdict) over all training runs;
  2. among those, the least total wall time, summed over every stage of every run (a stage that
     did not converge counts with the time it used, up to its budget).
Ties after both keep the configuration listed first in the study file (the adapter's defaults), and
a back-end that converges no stage in any configuration keeps that first one too: when nothing
converges, time only says which failure came soonest.

    python3 studies/tuning/pick_best.py results/tuning [--study studies/tuning.json]

writes results/tuning/selection.md (every configuration, ranked) and selection.json (the chosen
options per back-end, as the study file gives them). Standard library only.
"""
import argparse
import csv
import json
import os
import sys


def rank(rows, order):
    """rows: runs.csv dicts. order: labels in study order. Returns {solver: [(label, stats)] best first}."""
    stats = {}
    for r in rows:
        s = stats.setdefault(r["label"], {"solver": r["solver"], "stages": 0, "converged": 0, "time": 0.0})
        s["stages"] += 1
        s["converged"] += r["status"] == "converged"
        s["time"] += float(r["wall_time_s"])
    by_solver = {}
    for label, s in stats.items():
        s["share"] = s["converged"] / s["stages"] if s["stages"] else 0.0
        by_solver.setdefault(s["solver"], []).append((label, s))
    position = {label: k for k, label in enumerate(order)}
    for solver in by_solver:
        ranked = by_solver[solver]
        if all(s["converged"] == 0 for _, s in ranked):
            ranked.sort(key=lambda ls: position.get(ls[0], len(order)))
        else:
            ranked.sort(key=lambda ls: (-ls[1]["share"], ls[1]["time"], position.get(ls[0], len(order))))
    return by_solver


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("results", help="the tuning study's results folder (results/tuning)")
    ap.add_argument("--study", default=os.path.join(os.path.dirname(__file__), "..", "tuning.json"))
    a = ap.parse_args(argv)
    with open(os.path.join(a.results, "runs.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    with open(a.study) as f:
        study = json.load(f)
    options = {s["label"]: s.get("options", {}) for s in study["solvers"] if isinstance(s, dict)}
    order = [s["label"] if isinstance(s, dict) else s for s in study["solvers"]]
    ranked = rank(rows, order)
    scenes = sorted({r["scene"] for r in rows})

    md = ["# Tuning: each peer's best configuration", "",
          f"From `{a.results}/runs.csv` ({len(rows)} stage rows; scenes: {', '.join(scenes)}). Rule: the largest "
          "share of stages converged (the workbench's verdict), then the least total wall time (every stage of "
          "every run, unconverged ones with the time they used); ties keep the study file's order, and so does a "
          "back-end that converges nowhere (it keeps its adapter defaults). Made by "
          "`python3 studies/tuning/pick_best.py results/tuning`.", ""]
    chosen = {}
    for solver in sorted(ranked):
        md += [f"## {solver}", "", "| rank | configuration | options | stages converged | share | total time (s) |",
               "|---|---|---|---|---|---|"]
        for k, (label, s) in enumerate(ranked[solver], 1):
            opts = ", ".join(f"{key}={val}" for key, val in options.get(label, {}).items())
            md.append(f"| {k} | {label} | {opts} | {s['converged']} of {s['stages']} | {s['share']:.2f} | {s['time']:.3g} |")
        best, s = ranked[solver][0]
        chosen[solver] = {"label": best, "options": options.get(best, {}), "converged": s["converged"],
                          "stages": s["stages"], "total_time_s": s["time"]}
        md += ["", f"Chosen: `{best}`.", ""]
    with open(os.path.join(a.results, "selection.md"), "w") as f:
        f.write("\n".join(md) + "\n")
    with open(os.path.join(a.results, "selection.json"), "w") as f:
        json.dump(chosen, f, indent=1)
        f.write("\n")
    for solver, c in sorted(chosen.items()):
        print(f"{solver:14s} {c['label']:32s} {c['converged']}/{c['stages']} converged, {c['total_time_s']:.3g} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
