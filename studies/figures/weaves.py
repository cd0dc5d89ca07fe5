#!/usr/bin/env python3
"""The weaves study's report (results/weaves/, written by `iss study studies/weaves.json`).

    python studies/figures/weaves.py results/weaves studies/weaves.json

Writes into results/weaves/figures/: weaves.md (per scene and back-end: every stage's status,
iterations, energy and time, against the weave's size), time-against-size.png (stage III and all
stages, per back-end, against the crossings), and largest-weave.png (the largest weave's plan and
its stage III shape from the lowest-energy converged run, else newton's).
"""
import argparse
import json
import os
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(HERE)), "scripts"))
from output_file import OutputFileError, save_figure, write_output_file  # noqa: E402
from study_csv import StudyTableError, read_runs  # noqa: E402
from weave_figure import plan_and_shape_figure  # noqa: E402

STAGES = ["elastica", "twisted", "interlaced"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study_dir")
    ap.add_argument("study_file")
    args = ap.parse_args()
    try:
        runs = read_runs(args.study_dir)
    except (OSError, StudyTableError) as e:
        print(f"weaves.py: {e}", file=sys.stderr)
        return 2
    with open(args.study_file) as f:
        study = json.load(f)
    base = os.path.dirname(os.path.abspath(args.study_file))
    size = {}  # scene name -> (strands, crossings, edges, file)
    for rel in study["scenes"]:
        path = os.path.join(base, rel)
        with open(path) as f:
            sc = json.load(f)
        edges = sc["strands"][0].get("edges", sc.get("defaults", {}).get("edges", 21))
        size[sc["name"]] = (len(sc["strands"]), len(sc["crossings"]), edges, path)
    by = defaultdict(dict)  # (scene, label) -> stage -> row
    for r in runs:
        by[(r["scene"], r["label"])][r["stage"]] = r
    labels = list(dict.fromkeys(r["label"] for r in runs))
    scenes = sorted(size, key=lambda s: (s.split("-")[0], size[s][1]))

    lines = ["# Weaves: convergence, energy and time against size", "",
             "From `results/weaves/runs.csv` (`iss study studies/weaves.json`; one repeat each, so every time is "
             "one measurement). Status is the workbench's verdict; the energies are the stage's total.", ""]
    lines.append("| scene | strands | crossings | edges a strand | back-end | elastica | twisted | interlaced | "
                 "stage III iterations | stage III energy (J) | stage III violation | stage III time (s) | all stages (s) |")
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for s in scenes:
        strands, crossings, edges, _ = size[s]
        for lab in labels:
            st = by.get((s, lab))
            if not st:
                continue
            iii = st.get("interlaced", {})
            total = sum(float(st[k]["wall_time_s"]) for k in STAGES if k in st)
            lines.append(f"| {s} | {strands} | {crossings} | {edges} | {lab} | "
                         + " | ".join(st[k]["status"] if k in st else "-" for k in STAGES)
                         + f" | {iii.get('iterations', '-')} | {float(iii['energy']):.10g} | "
                           f"{float(iii['max_violation']):.1e} | {float(iii['wall_time_s']):.3g} | {total:.3g} |")
    out_dir = os.path.join(args.study_dir, "figures")
    try:
        os.makedirs(out_dir, exist_ok=True)
        write_output_file(os.path.join(out_dir, "weaves.md"), "\n".join(lines) + "\n")

        fig, axes = plt.subplots(1, 2, figsize=(10, 4))
        for ax, what in zip(axes, ["interlaced", "all"]):
            for lab in labels:
                for family, marker in (("plain", "o"), ("triaxial", "^")):
                    xs, ys, ok = [], [], []
                    for s in scenes:
                        st = by.get((s, lab))
                        if not st or not s.startswith(family):
                            continue
                        t = (float(st["interlaced"]["wall_time_s"]) if what == "interlaced"
                             else sum(float(st[k]["wall_time_s"]) for k in STAGES if k in st))
                        conv = all(st[k]["status"] == "converged" for k in STAGES if k in st)
                        xs.append(size[s][1]), ys.append(t), ok.append(conv)
                    if not xs:
                        continue
                    line, = ax.plot(xs, ys, marker=marker, ls="-", label=f"{lab} ({family})", mfc="none")
                    ax.plot([x for x, c in zip(xs, ok) if c], [y for y, c in zip(ys, ok) if c], marker, color=line.get_color())
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("crossings")
            ax.set_ylabel("wall time (s)")
            ax.set_title(("stage III" if what == "interlaced" else "all three stages")
                         + " (filled: every stage converged)", fontsize=9)
            ax.grid(True, which="both", alpha=0.3)
        axes[0].legend(fontsize=7)
        fig.tight_layout()
        save_figure(fig, os.path.join(out_dir, "time-against-size.png"), dpi=150)

        largest = max(scenes, key=lambda s: size[s][1])
        best = None
        for lab in labels:
            st = by.get((largest, lab), {}).get("interlaced")
            if st and st["status"] == "converged" and (best is None or float(st["energy"]) < float(best["energy"])):
                best = st
        if best is None:
            best = by.get((largest, "newton"), {}).get("interlaced")
        with open(size[largest][3]) as f:
            scene = json.load(f)
        result = None
        if best is not None:
            with open(os.path.join(args.study_dir, "results", best["run"] + ".json")) as f:
                result = json.load(f)
        save_figure(plan_and_shape_figure(scene, result, False), os.path.join(out_dir, "largest-weave.png"), dpi=150)
    except OutputFileError as e:
        print(f"weaves.py: {e}", file=sys.stderr)
        return e.exit_code
    print(f"wrote {out_dir}/weaves.md, time-against-size.png, largest-weave.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
