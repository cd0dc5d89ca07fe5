#!/usr/bin/env python3
"""pick_best.py's rule on made-up rows: share converged first, then total time, then study order."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pick_best import rank  # noqa: E402


def row(label, solver, status, t):
    return {"label": label, "solver": solver, "status": status, "wall_time_s": str(t)}


rows = [
    # a: 2 of 2 converged, slow; b: 2 of 2, fast; c: 1 of 2, fastest; d: ties b on both, listed later.
    row("x--a", "x", "converged", 5.0), row("x--a", "x", "converged", 5.0),
    row("x--b", "x", "converged", 1.0), row("x--b", "x", "converged", 1.0),
    row("x--c", "x", "converged", 0.1), row("x--c", "x", "time_limit", 0.1),
    row("x--d", "x", "converged", 1.0), row("x--d", "x", "converged", 1.0),
    row("y--only", "y", "failed", 3.0),
    # z converges nowhere: the first listed wins, not the fastest failure.
    row("z--base", "z", "failed", 9.0), row("z--quick", "z", "failed", 1.0),
]
ranked = rank(rows, ["x--a", "x--b", "x--c", "x--d", "y--only", "z--base", "z--quick"])
order = [label for label, _ in ranked["x"]]
assert order == ["x--b", "x--d", "x--a", "x--c"], order
assert ranked["y"][0][0] == "y--only" and ranked["y"][0][1]["share"] == 0.0
assert [label for label, _ in ranked["z"]] == ["z--base", "z--quick"]
print("1 passed, 0 failed")
