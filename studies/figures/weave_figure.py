#!/usr/bin/env python3
"""Picture of a weave (docs/weaves.md): its plan as a knot diagram, and, given a result, its shape.

    python studies/figures/weave_figure.py SCENE.json OUT.png [--result RESULT.json]

The plan draws every strand as its chord, with a gap in the lower strand at each crossing, so the
over/under orders read as in a drawing of a weave. With an iss-result/1 file it adds the last stage's
centre lines in 3D, coloured by strand family (the id's letter).
"""
import argparse
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "scripts"))
from output_file import OutputFileError, save_figure  # noqa: E402

FAMILY_COLOURS = {"r": "#c0392b", "c": "#2471a3", "a": "#c0392b", "b": "#2471a3"}
THIRD_FAMILY = "#229954"  # triaxial's family c (plain weaves call their columns c)


def colour(strand_id, triaxial):
    if triaxial and strand_id.startswith("c"):
        return THIRD_FAMILY
    return FAMILY_COLOURS.get(strand_id[0], "#555555")


def draw_plan(ax, scene, triaxial):
    strands = {s["id"]: s for s in scene["strands"]}
    # The gap is a third of the shortest distance between two crossings in plan.
    handles = np.array([c["handle"][:2] for c in scene["crossings"]]) if scene["crossings"] else np.zeros((0, 2))
    nearest = min((np.linalg.norm(handles[i + 1:] - handles[i], axis=1).min() for i in range(len(handles) - 1)),
                  default=0.0)
    gap = nearest / 3
    # Per strand, the positions along it where it passes under another (a gap is drawn there).
    under = {sid: [] for sid in strands}
    for c in scene["crossings"]:
        ids = c["order"].split(">")
        for sid in ids[1:]:
            s = strands[sid]
            a, b = np.array(s["start"][:2]), np.array(s["end"][:2])
            u = np.dot(np.array(c["handle"][:2]) - a, (b - a) / np.linalg.norm(b - a))
            under[sid].append(u)
    for sid, s in strands.items():
        a, b = np.array(s["start"][:2]), np.array(s["end"][:2])
        length = np.linalg.norm(b - a)
        d = (b - a) / length
        cuts = sorted(under[sid])
        pieces, at = [], 0.0
        for u in cuts:
            pieces.append((at, u - gap / 2))
            at = u + gap / 2
        pieces.append((at, length))
        for u0, u1 in pieces:
            p, q = a + u0 * d, a + u1 * d
            ax.plot([p[0], q[0]], [p[1], q[1]], color=colour(sid, triaxial), lw=2.2, solid_capstyle="butt")
        ax.plot(*a, "k^", ms=4)
        ax.plot(*b, "k^", ms=4)
    ax.set_aspect("equal")
    ax.set_title(f"{scene['name']}: plan, {len(strands)} strands, {len(scene['crossings'])} crossings "
                 "(gaps: the lower strand; triangles: supports)", fontsize=8)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_shape(ax, result, triaxial):
    stage = result["stages"][-1]
    for s in stage["strands"]:
        v = np.array(s["vertices"])
        ax.plot(v[:, 0], v[:, 1], v[:, 2], color=colour(s["id"], triaxial), lw=1.0)
    all_v = np.concatenate([np.array(s["vertices"]) for s in stage["strands"]])
    span = np.ptp(all_v, axis=0)
    # A weave is flat: its heights are drawn at least a quarter of its width, and the title says so.
    height = max(span[2], 0.25 * max(span[0], span[1]))
    exaggeration = height / span[2] if span[2] > 0 else 1.0
    ax.set_box_aspect((span[0], span[1], height))
    ax.locator_params(axis="z", nbins=3)
    ax.set_title(f"{result['solver']['name']}, stage {stage['stage']}: {stage['status']}, "
                 f"E = {stage['energy']['total']:.6g} J"
                 + (f" (heights x {exaggeration:.2g})" if exaggeration > 1.05 else ""), fontsize=8)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")


def plan_and_shape_figure(scene, result, triaxial):
    """The weave's plan and, given an iss-result/1 document (else None), its last stage's shape beside it."""
    fig = plt.figure(figsize=(11 if result else 5.5, 5.2))
    draw_plan(fig.add_subplot(1, 2 if result else 1, 1), scene, triaxial)
    if result:
        draw_shape(fig.add_subplot(1, 2, 2, projection="3d"), result, triaxial)
    fig.tight_layout()
    return fig


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene")
    ap.add_argument("out")
    ap.add_argument("--result")
    args = ap.parse_args()
    with open(args.scene) as f:
        scene = json.load(f)
    result = None
    if args.result:
        with open(args.result) as f:
            result = json.load(f)
    triaxial = any(s["id"].startswith("a") for s in scene["strands"])
    try:
        save_figure(plan_and_shape_figure(scene, result, triaxial), args.out, dpi=150)
    except OutputFileError as e:
        print(f"weave_figure.py: {e}", file=sys.stderr)
        return e.exit_code
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
