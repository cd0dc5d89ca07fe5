#!/usr/bin/env python3
"""Accuracy against run time, from one edge-count x tolerance study (studies/accuracy.json).

Separates the two errors of a computed energy E(n, tol):
  - discretisation error |E(n) - E_inf|, E(n) the energy at the tightest tolerance and E_inf the
    continuum limit estimated by Richardson extrapolation over edge counts that double;
  - solver error |E(n, tol) - E(n)|, what stopping early costs at a fixed discretisation.
For stage I the continuum limit is also known exactly (the pinned-pinned elastica, complete elliptic
integrals computed here by the arithmetic-geometric mean), so the extrapolation is checked against it.

Writes accuracy.md (tables: energies, Richardson estimates, errors, the cheapest edge count and
tolerance for each target accuracy) and figures/accuracy.{png,pdf} into the study folder.

    python studies/figures/accuracy.py results/accuracy --scene studies/scenes/case-study-v1.json \
        --scene studies/scenes/case-study-v1-interpolated.json
"""
import argparse
import csv
import json
import math
import os
import sys
from collections import defaultdict

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "scripts"))
from output_file import OutputFileError, save_figure, write_output_file  # noqa: E402

STAGES = ["elastica", "twisted", "interlaced"]
ORDER_AGREEMENT = 0.25  # kOrderAgreement of include/iss/accuracy.hpp


def fail(msg):
    print(f"accuracy.py: {msg}", file=sys.stderr)
    sys.exit(2)


# ---- the exact elastica (docs/model.md, "The three stages", I) -----------------------------------

def agm_K_E(m):
    """Complete elliptic integrals K(m), E(m) of parameter m = k^2 by the AGM (quadratic convergence)."""
    a, b, c = 1.0, math.sqrt(1.0 - m), math.sqrt(m)
    s, p = 0.5 * c * c, 0.5
    for _ in range(64):  # converges in ~6 steps; a fixed cap, since a - b can stall at one ulp
        if c * c <= 1e-34 * s or c == 0.0:
            break
        a, b = 0.5 * (a + b), math.sqrt(a * b)
        c = c * c / (4.0 * a)  # = (a_old - b_old) / 2 without the cancellation
        p *= 2.0
        s += p * c * c
    K = math.pi / (2.0 * a)
    return K, K * (1.0 - s)


def continuum_elastica_energy(B2, l_init, l_tar):
    """8 B2 K (E - (1-m) K) / l_init with m solving l_tar/l_init = 2E/K - 1 (bisection in m)."""
    target = l_tar / l_init
    lo, hi = 0.0, 1.0 - 1e-16
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        K, E = agm_K_E(mid)
        if 2.0 * E / K - 1.0 > target:
            lo = mid
        else:
            hi = mid
    m = 0.5 * (lo + hi)
    K, E = agm_K_E(m)
    return 8.0 * B2 * K * (E - (1.0 - m) * K) / l_init


def scene_elastica_energy(scene_path):
    try:
        with open(scene_path) as f:
            sc = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        fail(f"{scene_path}: cannot read the scene: {e}")
    defaults = sc.get("defaults", {})
    total = 0.0
    for k, s in enumerate(sc.get("strands", [])):
        mat = dict(defaults.get("material", {}))
        mat.update(s.get("material", {}))
        try:
            E, b, t = float(mat["E"]), float(mat["width"]), float(mat["thickness"])
            span = math.dist(s["start"], s["end"])
            total += continuum_elastica_energy(E * b * t ** 3 / 12.0, float(s["length"]), span)
        except (KeyError, TypeError, ValueError) as e:
            fail(f"{scene_path}: strands[{k}]: {e}")
    return total


# ---- reading the study -----------------------------------------------------------------------------

def read_runs(study_dir):
    path = os.path.join(study_dir, "runs.csv")
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        fail(f"{path}: {e}")
    need = {"run", "edges", "tolerance", "stage", "status", "energy", "wall_time_s", "iterations"}
    if not rows or not need <= set(rows[0]):
        fail(f"{path}: not a runs.csv of `iss study` (needs columns {sorted(need)})")
    data = defaultdict(dict)  # scene -> (stage, n, tol) -> row
    time_to = defaultdict(float)  # (run) -> cumulative time, by stage
    for i, r in enumerate(rows):
        try:
            n, tol = int(r["edges"]), float(r["tolerance"])
            r["E"], r["t"] = float(r["energy"]), float(r["wall_time_s"])
        except ValueError as e:
            fail(f"{path}: row {i + 2}: {e}")
        if r["stage"] not in STAGES:
            fail(f"{path}: row {i + 2}: unknown stage {r['stage']!r}")
        # A stage needs the stages before it: its cost is the pipeline's time up to it.
        time_to[r["run"]] += r["t"]
        r["t_cum"] = time_to[r["run"]]
        data[r.get("scene", "")][(r["stage"], n, tol)] = r
    return data


# ---- Richardson extrapolation ----------------------------------------------------------------------

def richardson(ns, Es):
    """Triples (n/4, n/2, n) -> (n, observed order p, E_inf); p is None where the differences change
    sign or vanish (no asymptotic regime)."""
    out = []
    for k in range(2, len(ns)):
        if ns[k] != 2 * ns[k - 1] or ns[k - 1] != 2 * ns[k - 2]:
            continue
        d1, d2 = Es[k - 1] - Es[k - 2], Es[k] - Es[k - 1]
        if d1 == 0 or d2 == 0 or (d1 > 0) != (d2 > 0):
            out.append((ns[k], None, None))
            continue
        p = math.log2(d1 / d2)
        if p <= 0.2:
            out.append((ns[k], p, None))
            continue
        out.append((ns[k], p, Es[k] + d2 / (2 ** p - 1)))
    return out


def g(x, digits=3):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{x:.{digits}g}"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("study_dir", help="results folder of the accuracy study (runs.csv)")
    ap.add_argument("--scene", required=True, action="append",
                    help="a scene file of the study (for the exact stage I energy); once per scene")
    ap.add_argument("--targets", default="1e-2,1e-3,1e-4,1e-5,1e-6,1e-7,1e-8",
                    help="relative energy errors to find the cheapest run for")
    args = ap.parse_args()
    try:
        targets = [float(t) for t in args.targets.split(",")]
    except ValueError:
        fail(f"--targets: not a comma-separated list of numbers: {args.targets!r}")

    all_data = read_runs(args.study_dir)
    exact = {}  # scene name -> exact stage I energy
    for path in args.scene:
        try:
            with open(path) as f:
                name = json.load(f).get("name", "")
        except (OSError, json.JSONDecodeError) as e:
            fail(f"{path}: cannot read the scene: {e}")
        exact[name] = scene_elastica_energy(path)
    missing = sorted(set(all_data) - set(exact))
    if missing:
        fail(f"--scene: no scene file given for {', '.join(missing)} (runs.csv has them)")
    first = next(iter(all_data.values()))
    ns = sorted({n for (_, n, _) in first})
    tols = sorted({t for (_, _, t) in first})
    tight = tols[0]
    lines = [f"# Accuracy against run time: `{os.path.basename(os.path.normpath(args.study_dir))}`", "",
             f"Scenes {', '.join(sorted(all_data))}; edge counts {', '.join(map(str, ns))}; tolerances {', '.join(g(t, 1) for t in tols)}. "
             f"E(n) is the energy at the tightest tolerance ({g(tight, 1)}). Discretisation error: "
             "|E(n) - E_inf| / E_inf, E_inf from Richardson extrapolation of the three finest edge counts "
             "(observed order p from their differences); its uncertainty is the change from the "
             "extrapolation one level coarser. Solver error: |E(n, tol) - E(n)| / E(n). Times are the "
             "pipeline's wall time up to and including the stage (a stage needs the ones before it), median "
             "of the study's repeats. Status is the workbench's verdict of that run; energies of runs that "
             "did not converge are used as they are, which is what a user would get. The crossing rule of "
             "each scene is its `crossing_point` (docs/accuracy.md).", ""]
    per_scene = {}
    for scene_name in sorted(all_data):
        data = all_data[scene_name]
        exact_I = exact[scene_name]
        lines += [f"# Scene {scene_name}", ""]
        summary = {}
        fig_rows = {}
        for stage in STAGES:
            E = {n: data[(stage, n, tight)]["E"] for n in ns if (stage, n, tight) in data}
            if len(E) < 3:
                continue
            sn = sorted(E)
            rich = richardson(sn, [E[n] for n in sn])
            good = [(n, p, e) for (n, p, e) in rich if e is not None]
            lines += [f"## {scene_name}: stage {stage}", ""]
            lines += ["| edges | status | iterations | E(n) (J) | observed order p | Richardson E_inf (J) |",
                      "|---|---|---|---|---|---|"]
            rmap = {n: (p, e) for (n, p, e) in rich}
            for n in sn:
                r = data[(stage, n, tight)]
                p, e = rmap.get(n, (None, None))
                lines.append(f"| {n} | {r['status']} | {r['iterations']} | {E[n]:.10f} | {g(p)} | "
                             f"{'n/a' if e is None else f'{e:.10f}'} |")
            lines.append("")
            # Asymptotic: the last two observed orders agree (ORDER_AGREEMENT, as iss solve --accuracy).
            last = [p for (_, p, _) in rich[-2:]]
            regular = (len(good) >= 2 and len(last) == 2 and all(p is not None and p > 0 for p in last)
                       and abs(last[0] - last[1]) <= ORDER_AGREEMENT)
            if good:
                n_best, p_best, E_inf = good[-1]
                unc = abs(E_inf - good[-2][2]) if len(good) >= 2 else float("nan")
            else:
                n_best, p_best, E_inf, unc = None, None, float("nan"), float("nan")
            ref_note = ""
            if stage == "elastica":
                ref_note = (f" The exact continuum energy (elliptic integrals) is {exact_I:.10f} J; the extrapolation "
                            f"differs from it by {abs(E_inf - exact_I):.2g} J ({abs(E_inf - exact_I) / exact_I:.2g} relative).")
            if regular:
                lines.append(f"Extrapolated E_inf = {E_inf:.10f} J ± {unc:.2g} J (relative {unc / abs(E_inf):.2g}), "
                             f"observed order {p_best:.3f} at n = {n_best} "
                             f"({'within' if abs(p_best - 2.0) <= ORDER_AGREEMENT else 'not within'} "
                             f"{ORDER_AGREEMENT} of the model's formal order 2).{ref_note}")
            else:
                lines.append(f"**No asymptotic regime**: the differences between edge counts are not those of a smooth "
                             f"O(h^p) error (orders {', '.join(g(p) for (_, p, _) in rich)}). "
                             + (f"The last extrapolation gives {E_inf:.8f} J"
                                + (f" ± {unc:.2g} J" if math.isfinite(unc) else " (one estimate only, no uncertainty)")
                                + ", to be read as an order of magnitude only." if good else "No extrapolation is possible.")
                             + ref_note)
            lines.append("")
            # The limit to measure errors against: exact for stage I, extrapolated otherwise.
            E_ref = exact_I if stage == "elastica" else E_inf
            summary[stage] = (E_ref, unc, regular)

            lines += ["| edges | discretisation error | " + " | ".join(f"solver error at {g(t, 1)}" for t in tols[1:]) + " |",
                      "|---|---|" + "---|" * (len(tols) - 1)]
            for n in sn:
                disc = abs(E[n] - E_ref) / abs(E_ref) if math.isfinite(E_ref) else float("nan")
                cells = []
                for t in tols[1:]:
                    r = data.get((stage, n, t))
                    cells.append("n/a" if r is None else g(abs(r["E"] - E[n]) / abs(E[n]), 2))
                lines.append(f"| {n} | {g(disc, 2)} | " + " | ".join(cells) + " |")
            lines.append("")

            # Cheapest (n, tol) per target total error.
            runs = [(n, t, data[(stage, n, t)]) for n in ns for t in tols if (stage, n, t) in data]
            pts = []
            for n, t, r in runs:
                err = abs(r["E"] - E_ref) / abs(E_ref) if math.isfinite(E_ref) else float("nan")
                pts.append((n, t, r, err))
            fig_rows[stage] = (pts, E, E_ref)
            floor = unc / abs(E_ref) if math.isfinite(unc) and E_ref else 0.0
            lines += ["| target relative error | cheapest edges | tolerance | status | error reached | time to this stage (s) |",
                      "|---|---|---|---|---|---|"]
            for target in targets:
                if stage != "elastica" and (not regular or target < 10 * floor):
                    lines.append(f"| {g(target, 1)} | cannot be certified | | | | |"
                                 if regular else f"| {g(target, 1)} | no reliable limit | | | | |")
                    continue
                ok = [(r["t_cum"], n, t, r, err) for (n, t, r, err) in pts if err <= target]
                if not ok:
                    lines.append(f"| {g(target, 1)} | not reached | | | | |")
                    continue
                tc, n, t, r, err = min(ok, key=lambda z: z[0])
                lines.append(f"| {g(target, 1)} | {n} | {g(t, 1)} | {r['status']} | {g(err, 2)} | {tc:.4g} |")
            lines += ["", "(\"cannot be certified\": the target is within 10x of the extrapolation's own uncertainty.)", ""]
        per_scene[scene_name] = (fig_rows, summary)

    out_md = os.path.join(args.study_dir, "accuracy.md")
    write_output_file(out_md, "\n".join(lines) + "\n")

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        fail("matplotlib is missing: run from the project's .venv (scripts/setup-studies.sh)")
    scenes = sorted(per_scene)
    stages = [s for s in STAGES if any(s in per_scene[sc][0] for sc in scenes)]
    fig, axes = plt.subplots(len(scenes) + 1, len(stages), figsize=(4.6 * len(stages), 4.1 * (len(scenes) + 1)),
                             squeeze=False)
    for row, scene_name in enumerate(scenes):
        fig_rows = per_scene[scene_name][0]
        for k, stage in enumerate(stages):
            if stage not in fig_rows:
                continue
            pts, E, E_ref = fig_rows[stage]
            ax = axes[row][k]
            for t in tols:
                xs = [r["t_cum"] for (n, tt, r, err) in pts if tt == t and err > 0]
                ys = [err for (n, tt, r, err) in pts if tt == t and err > 0]
                ax.loglog(xs, ys, "o-", ms=4, label=f"tol {g(t, 1)}")
                for (n, tt, r, err) in pts:
                    if tt == t and t == tight and err > 0:
                        ax.annotate(str(n), (r["t_cum"], err), fontsize=7, xytext=(3, 3), textcoords="offset points")
            ax.set_title(f"{scene_name}\n{stage}: error against time", fontsize=9)
            ax.set_xlabel("wall time up to this stage (s)")
            ax.set_ylabel("relative energy error")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
    for k, stage in enumerate(stages):
        ax = axes[len(scenes)][k]
        for scene_name in scenes:
            fig_rows = per_scene[scene_name][0]
            if stage not in fig_rows:
                continue
            pts, E, E_ref = fig_rows[stage]
            sn = sorted(E)
            disc = [abs(E[n] - E_ref) / abs(E_ref) if math.isfinite(E_ref) else float("nan") for n in sn]
            ax.loglog(sn, [max(d, 1e-16) for d in disc], "s-", label=scene_name)
        ax.loglog(ns, [1e-1 * (ns[0] / n) ** 2 for n in ns], "k--", lw=0.8, label="slope -2")
        ax.set_xlabel("edges per strand")
        ax.set_ylabel("relative error of E(n)")
        ax.set_title(f"{stage}: discretisation error against " + ("the exact elastica" if stage == "elastica" else "Richardson E_inf"),
                     fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig_dir = os.path.join(args.study_dir, "figures")
    os.makedirs(fig_dir, exist_ok=True)
    for ext in ("png", "pdf"):
        save_figure(fig, os.path.join(fig_dir, f"accuracy.{ext}"), dpi=130)
    print(f"accuracy.py: wrote {out_md} and {fig_dir}/accuracy.png")


if __name__ == "__main__":
    try:
        main()
    except OutputFileError as e:
        print(f"accuracy.py: {e}", file=sys.stderr)
        sys.exit(e.exit_code)
