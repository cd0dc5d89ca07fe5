#!/usr/bin/env python3
"""Summarises a stress study's runs.csv: runs, success rate per back-end (a run succeeds when all its
stages converged), every non-converged stage, and the twisted-stage energies of the twist sweep.
Usage: scripts/stress/summarise.py RESULTS/STUDY/runs.csv [...]"""
import csv
import sys
from collections import defaultdict

for path in sys.argv[1:]:
    rows = list(csv.DictReader(open(path)))
    runs = defaultdict(list)
    for r in rows:
        runs[(r["run"], r["label"])].append(r)
    print("## %s: %d runs, %d stage rows" % (path, len(runs), len(rows)))
    per = defaultdict(lambda: [0, 0])
    for (run, label), st in runs.items():
        per[label][1] += 1
        per[label][0] += all(s["status"] == "converged" for s in st)
    for label, (ok, n) in sorted(per.items()):
        print("  %-14s %3d / %3d runs fully converged (%.0f%%)" % (label, ok, n, 100.0 * ok / n))
    print("  not converged:")
    for r in rows:
        if r["status"] != "converged":
            print("    %-28s %-13s %-10s %-14s it %5s  E %-14.10g viol %.1e kkt %.1e  t %.2fs  %s" % (
                r["scene"], r["label"], r["stage"], r["status"], r["iterations"], float(r["energy"]),
                float(r["max_violation"]), float(r["kkt_residual"]), float(r["wall_time_s"]),
                r["solver_message"][:90]))
    tw = [r for r in rows if r["scene"].startswith("stress-twist") and r["stage"] == "twisted"]
    if tw:
        print("  twist sweep, stage II energy (J) and iterations:")
        for r in tw:
            print("    %-20s %-13s %-14s %-16.10g it %s" % (r["scene"], r["label"], r["status"], float(r["energy"]),
                                                     r["iterations"]))
