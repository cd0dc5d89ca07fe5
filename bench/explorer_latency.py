"""Latency of the explorer (a benchmark, not a test; docs/explorer.md): a case-study scene on the page
with Debian's chromium connected headless, and N handle moves as a drag makes them: a pseudo-random
walk of steps of 0.25 m (about one edge length, so most steps select other vertices) in a random
horizontal direction, kept within a disc around the scene's handle. Per move, the time from the change (what the page's handle controls
call) to the new shape and its verdict pushed to the page (the server's flush after the drawing
messages), and to its smallest reduced-Hessian eigenvalue shown after it. Writes latency.csv (one row a move) and latency.md (the distribution) to the
output folder, through the scripts' one writer.

    bash scripts/run-explorer-latency.sh        # results/explorer/latency.{csv,md}

A move whose handle selects the vertices some earlier move selected poses a problem solved before,
and the stage cache answers it without solving; the table reports the moves that re-solved stage III
apart from those, and the target (median <= 30 ms) is read on the re-solved ones.
"""
import argparse
import csv
import io
import math
import os
import platform
import random
import socket
import statistics
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, ".."))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
from output_file import write_output_file  # noqa: E402

from iss.explore import Explorer  # noqa: E402


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def quantile(v, q):
    v = sorted(v)
    return v[min(len(v) - 1, int(q * len(v)))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", default=os.path.join(ROOT, "studies", "scenes", "case-study-v1.json"))
    ap.add_argument("--moves", type=int, default=200)
    ap.add_argument("--radius", type=float, default=0.8, help="m, of the disc the handle moves in")
    ap.add_argument("--step", type=float, default=0.25, help="m, of each move")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "explorer"))
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    port = free_port()
    explorer = Explorer(args.scene, port=port)
    arrived, assessed = threading.Event(), threading.Event()
    shapes, stabilities = [], []
    explorer.on_shape.append(lambda s: (shapes.append((time.perf_counter(), s)), arrived.set()))
    explorer.on_stability.append(lambda s: (stabilities.append(time.perf_counter()), assessed.set()))
    rows = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=args.chromium, headless=True,
                                    args=["--use-angle=swiftshader", "--enable-unsafe-swiftshader"])
        page = browser.new_page()
        page.goto(f"http://127.0.0.1:{port}/")
        page.wait_for_selector("text=converged", timeout=30000)
        base = explorer.editing.crossings[0].handle
        rng = random.Random(args.seed)
        x, y = base[0], base[1]
        for k in range(args.moves):
            while True:  # the next step of the walk that stays in the disc
                a = 2 * math.pi * rng.random()
                nx, ny = x + args.step * math.cos(a), y + args.step * math.sin(a)
                if math.hypot(nx - base[0], ny - base[1]) <= args.radius:
                    break
            x, y = nx, ny
            target = (x, y, base[2])
            arrived.clear()
            assessed.clear()
            t0 = time.perf_counter()
            explorer.set_handle(0, target)
            if not arrived.wait(30) or not assessed.wait(30):
                raise SystemExit(f"explorer_latency: move {k} got no shape within 30 s")
            t1, shape = shapes[-1]
            t2 = stabilities[-1]
            st3 = shape.result.stages[-1]
            resolved = not getattr(st3, "reused_from", "") and getattr(st3, "reused_subproblems", 0) < st3.subproblems
            rows.append({"move": k, "x": target[0], "y": target[1], "z": target[2], "latency_ms": 1e3 * (t1 - t0), "stability_ms": 1e3 * (t2 - t0),
                         "solve_ms": 1e3 * shape.seconds, "stage3_resolved": int(resolved),
                         "stage3_iterations": st3.iterations, "converged": int(shape.converged),
                         "energy": st3.energy})
            explorer.wait_idle()
        browser.close()
    explorer.close()

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    os.makedirs(args.out, exist_ok=True)
    write_output_file(os.path.join(args.out, "latency.csv"), buf.getvalue())

    def line(what, sel):
        if not sel:
            return f"| {what} | 0 | | | | | | |"
        lat = [r["latency_ms"] for r in sel]
        stab = [r["stability_ms"] for r in sel]
        return (f"| {what} | {len(sel)} | {statistics.median(lat):.1f} | {quantile(lat, 0.9):.1f} | {max(lat):.1f} | "
                f"{statistics.median(stab):.1f} | "
                f"{statistics.median(r['stage3_iterations'] for r in sel):.0f} | "
                f"{sum(r['converged'] for r in sel)} |")
    resolved = [r for r in rows if r["stage3_resolved"]]
    cached = [r for r in rows if not r["stage3_resolved"]]
    md = [
        "# Explorer latency: a handle move re-solved and pushed to the page",
        "",
        f"`bash scripts/run-explorer-latency.sh`: scene `{os.path.relpath(args.scene, ROOT)}`, newton, {args.moves} "
        f"moves of handle 1 as a drag makes them: a pseudo-random walk (seed {args.seed}) of steps of {args.step} m "
        f"within a disc of radius {args.radius} m around its position, each solve warm-started from the shape "
        "before, Debian's chromium connected headless (rendering in software, on the same two cores). Latency: from the change (what the page's handle "
        "controls call) to the new shape and its verdict flushed to the "
        "page's websocket (`latency`), and to the smallest reduced-Hessian eigenvalue shown after it (`with "
        "stability`: the eigenvalues of every stage's reduced Hessian, computed after the shape is shown); each "
        "move waits for the one before. Machine: "
        f"{platform.machine()}, {os.cpu_count()} cores, shared with other jobs while measured "
        f"(load average {os.getloadavg()[0]:.1f} at the end).",
        "",
        "| moves | count | latency median (ms) | 90 % (ms) | max (ms) | with stability, median (ms) | "
        "median stage III iterations | converged |",
        "|---|---|---|---|---|---|---|---|",
        line("stage III re-solved (warm start)", resolved),
        line("stage III from the cache (vertices selected before)", cached),
        line("all", rows),
        "",
        "Target: median <= 30 ms on the re-solved moves. Stages I and II are reused on every move (the handle "
        "does not enter them). Every row: `latency.csv`.",
    ]
    write_output_file(os.path.join(args.out, "latency.md"), "\n".join(md) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main()
