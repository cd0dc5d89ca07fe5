#!/usr/bin/env python3
"""Figures and meshes from a study's results/<study>/ folder (written by `iss study`).

    python studies/figures/make_figures.py results/case-study [--work-precision results/work-precision]

Writes into results/<study>/figures/ (PNG at 300 dpi and PDF):
  convergence-<stage>.png      energy error and violation against iteration and time, per back-end
  profile-time.png, profile-evaluations.png   Dolan-More performance profiles over all scenes and stages
  figure3.png                  the paper's Figure 3: graph, flat state, elasticas, twisted, variants 1 and 2
  figure4.png                  the paper's Figure 4: the six overlap orders at handle h1
  work-precision.png           wall time against final energy error over a tolerance sweep (if given)
and time-to-target.md (time to reach relative energy errors 1e-2 ... 1e-8), and an OBJ ribbon mesh of
every final shape in results/<study>/meshes/.
"""
import argparse
import json
import math
import os
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "scripts"))
from output_file import OutputFileError, output_text, save_figure, write_output_file  # noqa: E402
from study_csv import StudyTableError, distinct_problems, read_histories, read_runs  # noqa: E402

STAGES = ["elastica", "twisted", "interlaced"]
TARGETS = [1e-2, 1e-4, 1e-6, 1e-8]
# A history point counts towards a target energy error only once it is also this feasible (m or rad).
TARGET_FEASIBILITY = 1e-6
FLOOR = 1e-17  # plotted in place of an exact zero on log axes
STRAND_COLOURS = ["#c0392b", "#2471a3", "#229954", "#b7950b", "#7d3c98", "#ca6f1e"]
DPI = 300


def fnum(s):
    return float(s) if s not in ("", None) else math.nan


def save(fig, out_dir, name):
    os.makedirs(out_dir, exist_ok=True)
    save_figure(fig, os.path.join(out_dir, name + ".png"), dpi=DPI, bbox_inches="tight")
    save_figure(fig, os.path.join(out_dir, name + ".pdf"), bbox_inches="tight")
    plt.close(fig)


def labels_in_order(rows):
    seen = []
    for r in rows:
        if r["label"] not in seen:
            seen.append(r["label"])
    return seen


def label_style(labels):
    cmap = plt.get_cmap("tab10")
    return {lab: cmap(i % 10) for i, lab in enumerate(labels)}


# --------------------------------------------------------------------------------------------------
def convergence_figures(histories, out_dir, scene):
    hist = [h for h in histories if h["scene"] == scene]
    if not hist:
        return []
    labels = labels_in_order(hist)
    colour = label_style(labels)
    made = []
    for stage in STAGES:
        hs = [h for h in hist if h["stage"] == stage]
        if not hs:
            continue
        fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
        for lab in labels:
            runs = defaultdict(list)
            for h in hs:
                if h["label"] == lab:
                    runs[h["run"]].append(h)
            for run, pts in runs.items():
                it = np.array([int(p["iteration"]) for p in pts])
                t = np.array([fnum(p["time_s"]) for p in pts])
                err = np.array([max(fnum(p["energy_error"]), FLOOR) for p in pts])
                vio = np.array([max(fnum(p["max_violation"]), FLOOR) for p in pts])
                kw = dict(color=colour[lab], lw=1.2, label=lab)
                axes[0, 0].semilogy(it, err, **kw)
                axes[1, 0].semilogy(it, vio, **kw)
                axes[0, 1].loglog(np.maximum(t, 1e-6), err, **kw)
                axes[1, 1].loglog(np.maximum(t, 1e-6), vio, **kw)
        axes[0, 0].set_ylabel("relative energy error")
        axes[1, 0].set_ylabel("max constraint violation (m or rad)")
        axes[1, 0].set_xlabel("iteration (NLopt: evaluation; AL: outer iteration)")
        axes[1, 1].set_xlabel("wall time (s)")
        for ax in axes.flat:
            ax.grid(True, which="major", alpha=0.3)
        handles, labs = axes[0, 0].get_legend_handles_labels()
        uniq = dict(zip(labs, handles))
        fig.legend(uniq.values(), uniq.keys(), loc="lower center", ncol=min(len(uniq), 5), frameon=False)
        fig.suptitle(f"Convergence, stage {stage}, scene {scene} (error against the study's reference energy)")
        fig.tight_layout(rect=(0, 0.06, 1, 0.96))
        save(fig, out_dir, f"convergence-{stage}")
        made.append(f"convergence-{stage}")
    return made


# --------------------------------------------------------------------------------------------------
def time_to_target(runs, histories, out_dir):
    by = defaultdict(list)
    for h in histories:
        by[(h["run"], h["stage"])].append(h)
    lines = [
        "# Time to reach a relative energy error",
        "",
        f"First history point with relative energy error <= target and violation <= {TARGET_FEASIBILITY:g}, "
        "in seconds of the stage's wall time (iterations in brackets); `never` means the back-end did not get "
        "there within its budget. Errors are against the study's reference energy of each scene and stage.",
        "",
        "| scene | stage | back-end | " + " | ".join(f"{t:g}" for t in TARGETS) + " |",
        "|---|---|---|" + "---|" * len(TARGETS),
    ]
    for r in runs:
        pts = by.get((r["run"], r["stage"]), [])
        cells = []
        for target in TARGETS:
            hit = next(
                (p for p in pts if fnum(p["energy_error"]) <= target and fnum(p["max_violation"]) <= TARGET_FEASIBILITY),
                None,
            )
            cells.append("never" if hit is None else f"{fnum(hit['time_s']):.3g} ({hit['iteration']})")
        lines.append(f"| {r['scene']} | {r['stage']} | {r['label']} | " + " | ".join(cells) + " |")
    write_output_file(os.path.join(out_dir, "time-to-target.md"), "\n".join(lines) + "\n")


# --------------------------------------------------------------------------------------------------
def performance_profiles(runs, out_dir, feasibility=1e-9, energy_tol=1e-6):
    labels = labels_in_order(runs)
    colour = label_style(labels)
    problems = defaultdict(dict)
    for r in runs:
        problems[(r["scene"], r["stage"], r["tolerance"], r["edges"], r["overlap"])][r["label"]] = r
    rule = (f"solved: status converged, violation <= {feasibility:g}, energy within {energy_tol:g} (relative) "
            "of the best converged energy of the problem")
    made = []
    for what, key in (("time", "wall_time_s"), ("evaluations", None)):
        costs = {lab: [] for lab in labels}
        for p, by_label in problems.items():
            conv = [float(r["energy"]) for r in by_label.values() if r["status"] == "converged"]
            best_e = min(conv) if conv else None
            cost = {}
            for lab, r in by_label.items():
                ok = (r["status"] == "converged" and float(r["max_violation"]) <= feasibility and best_e is not None
                      and abs(float(r["energy"]) - best_e) <= energy_tol * max(abs(best_e), 1e-300))
                if ok:
                    c = float(r[key]) if key else sum(int(r[k]) for k in ("evals_energy", "evals_gradient",
                                                                          "evals_constraints", "evals_jacobian",
                                                                          "evals_hessian"))
                    cost[lab] = max(c, 1e-9)
            best = min(cost.values()) if cost else None
            for lab in labels:
                costs[lab].append(cost[lab] / best if lab in cost else math.inf)
        fig, ax = plt.subplots(figsize=(8, 5))
        finite = [c for cs in costs.values() for c in cs if math.isfinite(c)]
        tau_max = max(finite) * 2 if finite else 10
        taus = np.logspace(0, math.log10(max(tau_max, 2)), 400)
        n = len(problems)
        for lab in labels:
            arr = np.array(costs[lab])
            rho = [(arr <= t).sum() / n for t in taus]
            ax.step(taus, rho, where="post", color=colour[lab], label=f"{lab} ({int(np.isfinite(arr).sum())}/{n})")
        ax.set_xscale("log")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel(f"ratio to the best {what} on each problem (tau)")
        ax.set_ylabel("fraction of problems solved within tau")
        ax.set_title(f"Performance profile of {what}: {n} problems (scene x stage)")
        ax.text(0.01, -0.2, rule, transform=ax.transAxes, fontsize=8, va="top")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
        save(fig, out_dir, f"profile-{what}")
        made.append(f"profile-{what}")
    return made


# --------------------------------------------------------------------------------------------------
def work_precision(wp_dir, out_dir):
    runs = read_runs(wp_dir)
    labels = labels_in_order(runs)
    colour = label_style(labels)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), sharey=True)
    for ax, stage in zip(axes, STAGES):
        for lab in labels:
            pts = [(max(fnum(r["energy_error"]), FLOOR), float(r["wall_time_s"]), r["status"], float(r["tolerance"]))
                   for r in runs if r["label"] == lab and r["stage"] == stage and not math.isnan(fnum(r["energy_error"]))]
            if not pts:
                continue
            pts.sort(key=lambda p: -p[3])
            e = [p[0] for p in pts]
            t = [p[1] for p in pts]
            ax.loglog(e, t, "-", color=colour[lab], lw=1, label=lab)
            for p in pts:
                ax.loglog(p[0], p[1], "o" if p[2] == "converged" else "x", color=colour[lab], ms=5)
        ax.set_title(f"stage {stage}")
        ax.set_xlabel("final relative energy error")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("wall time (s, median of repeats)")
    axes[0].legend(fontsize=8)
    fig.suptitle("Work against precision over a tolerance sweep (o converged, x not converged by the verdict)")
    fig.tight_layout()
    save(fig, out_dir, "work-precision")
    return ["work-precision"]


# --------------------------------------------------------------------------------------------------
def load_result(path):
    with open(path) as f:
        return json.load(f)


def ribbon_quads(vertices, directors, width):
    """One quad per edge at true width: x_j +- b/2 m1^j, x_{j+1} +- b/2 m1^j."""
    v = np.asarray(vertices)
    d = np.asarray(directors)
    quads = []
    for j in range(len(d)):
        h = 0.5 * width * d[j]
        quads.append([v[j] - h, v[j + 1] - h, v[j + 1] + h, v[j] + h])
    return quads


def draw_ribbons(ax, strands, widths, title):
    allp = []
    for k, s in enumerate(strands):
        quads = ribbon_quads(s["vertices"], s["directors"], widths[k])
        poly = Poly3DCollection(quads, facecolor=STRAND_COLOURS[k % len(STRAND_COLOURS)], edgecolor="k",
                                linewidths=0.15, alpha=0.95)
        ax.add_collection3d(poly)
        allp.extend(p for q in quads for p in q)
    allp = np.array(allp)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    ctr, span = (lo + hi) / 2, max(hi - lo) / 2 * 1.05
    ax.set_xlim(ctr[0] - span, ctr[0] + span)
    ax.set_ylim(ctr[1] - span, ctr[1] + span)
    ax.set_zlim(max(0, ctr[2] - span), max(0, ctr[2] - span) + 2 * span)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=22, azim=-90)  # between the chords at 0, 60 and 120 degrees
    ax.set_title(title, fontsize=9)
    ax.set_xticks([]), ax.set_yticks([]), ax.set_zticks([])


def scene_widths(scene):
    default = scene.get("defaults", {}).get("material", {}).get("width", 0.150)
    return [s.get("material", {}).get("width", default) for s in scene["strands"]]


def graph_panel(ax, scene):
    for k, s in enumerate(scene["strands"]):
        a, b = np.array(s["start"]), np.array(s["end"])
        ax.plot([a[0], b[0]], [a[1], b[1]], color=STRAND_COLOURS[k % len(STRAND_COLOURS)], lw=2)
        for p in (a, b):
            ax.annotate(s["id"], p[:2], fontsize=9, ha="center", va="center",
                        bbox=dict(boxstyle="circle,pad=0.2", fc="white", ec="k", lw=0.5))
    for c in scene.get("crossings", []):
        h = np.array(c["handle"])
        ax.plot(h[0], h[1], "ko", ms=4)
        ax.annotate(c["order"], h[:2], xytext=(8, 8), textcoords="offset points", fontsize=9)
    ax.set_aspect("equal")
    ax.set_title("graph representation (plan)", fontsize=9)
    ax.axis("off")


def flat_strands(scene):
    out = []
    edges_default = scene.get("defaults", {}).get("edges", 21)
    for s in scene["strands"]:
        a, b = np.array(s["start"], float), np.array(s["end"], float)
        n = s.get("edges", edges_default)
        c = (b - a) / np.linalg.norm(b - a)
        n0 = np.cross([0, 0, 1], c)
        n0 /= np.linalg.norm(n0)
        mid = (a + b) / 2
        L = s["length"]
        vs = [mid + (-L / 2 + L * i / n) * c for i in range(n + 1)]
        out.append({"vertices": vs, "directors": [n0] * n})
    return out


def pick_result(study_dir, scene_name, preferred):
    """The result of a scene from the first preferred back-end whose stages all converged, else any."""
    res_dir = os.path.join(study_dir, "results")
    files = sorted(f for f in os.listdir(res_dir) if f.startswith(scene_name + "__"))
    ranked = []
    for f in files:
        r = load_result(os.path.join(res_dir, f))
        label = r["solver"]["name"]
        ok = all(s["status"] == "converged" for s in r["stages"])
        rank = (0 if ok else 1, preferred.index(label) if label in preferred else len(preferred))
        ranked.append((rank, f, r))
    ranked.sort(key=lambda x: x[0])
    return ranked[0][2] if ranked else None


def stage_of(result, name):
    return next(s for s in result["stages"] if s["stage"] == name)


def figure3(study_dir, out_dir, scenes, preferred):
    v1, v2 = scenes.get("case-study-v1"), scenes.get("case-study-v2")
    r1 = pick_result(study_dir, "case-study-v1", preferred) if v1 else None
    r2 = pick_result(study_dir, "case-study-v2", preferred) if v2 else None
    if not (v1 and r1):
        return []
    fig = plt.figure(figsize=(18, 3.6))
    ax = fig.add_subplot(1, 6, 1)
    graph_panel(ax, v1)
    w = scene_widths(v1)
    panels = [(flat_strands(v1), "flat initial state"),
              (stage_of(r1, "elastica")["strands"], "system of elasticas (stage I)"),
              (stage_of(r1, "twisted")["strands"], "twisted elasticas (stage II)"),
              (stage_of(r1, "interlaced")["strands"], "interlaced, variant 1")]
    if r2:
        panels.append((stage_of(r2, "interlaced")["strands"], "interlaced, variant 2"))
    for k, (strands, title) in enumerate(panels):
        draw_ribbons(fig.add_subplot(1, 6, k + 2, projection="3d"), strands, w, title)
    who = r1["solver"]["name"] + ("" if not r2 else ", " + r2["solver"]["name"])
    fig.suptitle(f"Figure 3 of the paper, recomputed (back-end: {who}; ribbons at true width)", fontsize=10)
    save(fig, out_dir, "figure3")
    return ["figure3"]


def figure4(study_dir, out_dir, scenes, preferred):
    names = ["case-study-v1", "case-study-order-1-3-2", "case-study-order-2-1-3", "case-study-order-2-3-1",
             "case-study-order-3-1-2", "case-study-order-3-2-1"]
    names = [n for n in names if n in scenes]
    if not names:
        return []
    fig = plt.figure(figsize=(15, 9))
    for k, name in enumerate(names):
        r = pick_result(study_dir, name, preferred)
        if r is None:
            continue
        st = stage_of(r, "interlaced")
        order = scenes[name]["crossings"][0]["order"]
        draw_ribbons(fig.add_subplot(2, 3, k + 1, projection="3d"), st["strands"], scene_widths(scenes[name]),
                     f"order {order}: {st['status']}, E = {st['energy']['total']:.4f} J ({r['solver']['name']})")
    fig.suptitle("Figure 4 of the paper, recomputed: the six overlap orders at handle h1", fontsize=11)
    save(fig, out_dir, "figure4")
    return ["figure4"]


def write_meshes(study_dir, scenes):
    res_dir = os.path.join(study_dir, "results")
    mesh_dir = os.path.join(study_dir, "meshes")
    os.makedirs(mesh_dir, exist_ok=True)
    count = 0
    for f in sorted(os.listdir(res_dir)):
        if not f.endswith(".json"):
            continue
        r = load_result(os.path.join(res_dir, f))
        scene = scenes.get(r["scene"])
        widths = scene_widths(scene) if scene else [0.150] * len(r["stages"][-1]["strands"])
        final = r["stages"][-1]
        lines = [f"# iss ribbon mesh: scene {r['scene']}, back-end {r['solver']['name']}, stage {final['stage']} "
                 f"({final['status']}), metres", ""]
        base = 1
        for k, s in enumerate(final["strands"]):
            v = np.asarray(s["vertices"])
            d = np.asarray(s["directors"])
            # A continuous ribbon: at each vertex the mean of its edges' directors.
            vd = np.vstack([d[:1], 0.5 * (d[:-1] + d[1:]), d[-1:]])
            vd /= np.linalg.norm(vd, axis=1)[:, None]
            lines.append(f"o strand_{s['id']}")
            for p, q in zip(v, vd):
                for sign in (-1, 1):
                    x = p + sign * 0.5 * widths[k] * q
                    lines.append(f"v {x[0]:.9f} {x[1]:.9f} {x[2]:.9f}")
            for j in range(len(v) - 1):
                a = base + 2 * j
                lines.append(f"f {a} {a + 2} {a + 3} {a + 1}")
            base += 2 * len(v)
        write_output_file(os.path.join(mesh_dir, f[:-5] + ".obj"), "\n".join(lines) + "\n")
        count += 1
    return count


# --------------------------------------------------------------------------------------------------
def newton_benchmark(runs, histories, out_dir, fast="newton", slow="ipopt-lbfgs", exact="ipopt-exact", target=1e-6):
    """Ratios measured in one study run: newton's time to converge against ipopt-lbfgs's time to reach
    a relative energy error of `target` (or its whole budget: then a lower bound) and against
    ipopt-exact's time to converge."""
    by_run = defaultdict(list)
    for h in histories:
        by_run[(h["run"], h["stage"])].append(h)
    table = {}
    for r in runs:
        table[(r["scene"], r["stage"], r["label"])] = r
    scenes = sorted({r["scene"] for r in runs})
    lines = ["# Newton against Ipopt, measured in one run of this study", "",
             "Times are stage wall times (median of each back-end's repeats; the back-ends of one scene take "
             "their repeats in turn, so a slow phase of the machine falls on all of them alike). "
             f"`{slow}` time is the first history "
             f"point with relative energy error <= {target:g} and violation <= {TARGET_FEASIBILITY:g}; where it never "
             "got there, its whole stage time, and the ratio is a lower bound (marked >=).", "",
             f"`{fast}` iterations are summed over the stage's subproblems (stages I and II: one per strand; "
             "stage III: one per connected group of strands); the largest subproblem's count follows in brackets.", "",
             f"| scene | stage | {fast} status | {fast} iterations (largest subproblem) | {fast} time (s) | {exact} status | "
             f"{exact} time (s) | {slow} to {target:g} (s) | ratio {slow}/{fast} | ratio {exact}/{fast} | E {fast} (J) | "
             f"E {slow} (J) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    ratios_slow, ratios_exact, ratios_exact_hit, iters, sub_iters = [], [], [], [], []
    for sc in scenes:
        for st in STAGES:
            f, e, l = (table.get((sc, st, lab)) for lab in (fast, exact, slow))
            if not f:
                continue
            tf = float(f["wall_time_s"])
            iters.append(int(f["iterations"]))
            sub = int(f.get("largest_subproblem_iterations") or 0)  # 0: not recorded (older runs.csv)
            if sub:
                sub_iters.append(sub)
            it_cell = f"{f['iterations']} ({sub})" if sub else f"{f['iterations']}"
            cell_e, rex = "n/a", "n/a"
            if e:
                te = float(e["wall_time_s"])
                cell_e = f"{te:.4g}"
                rex = f"{te / tf:.1f}" if e["status"] == "converged" else f">= {te / tf:.1f}"
                ratios_exact.append(te / tf)
                ratios_exact_hit.append((te / tf, e["status"] == "converged"))
            cell_l, rsl, el = "n/a", "n/a", "n/a"
            if l:
                el = f"{float(l['energy']):.10g}"
                pts = by_run.get((l["run"], st), [])
                hit = next((p for p in pts if fnum(p["energy_error"]) <= target
                            and fnum(p["max_violation"]) <= TARGET_FEASIBILITY), None)
                tl = fnum(hit["time_s"]) if hit else float(l["wall_time_s"])
                cell_l = f"{tl:.4g}" + ("" if hit else " (never)")
                rsl = (f"{tl / tf:.0f}" if hit else f">= {tl / tf:.0f}")
                ratios_slow.append((tl / tf, hit is not None))
            lines.append(f"| {sc} | {st} | {f['status']} | {it_cell} | {tf:.4g} | "
                         f"{e['status'] if e else 'n/a'} | {cell_e} | {cell_l} | {rsl} | {rex} | "
                         f"{float(f['energy']):.10g} | {el} |")
    if ratios_slow:
        lines += ["", f"{slow}/{fast}: " + ratio_summary(ratios_slow, f"reached {target:g}", "never did")]
    if ratios_exact:
        lines += [f"{exact}/{fast}: " + ratio_summary(ratios_exact_hit, "converged", "did not")]
    if iters:
        lines += [f"{fast} iterations per stage (summed over the stage's subproblems): max {max(iters)}, "
                  f"median {sorted(iters)[len(iters) // 2]}."]
    if sub_iters:
        lines += [f"{fast} iterations of the largest subproblem of a stage: max {max(sub_iters)}, median "
                  f"{sorted(sub_iters)[len(sub_iters) // 2]}; {sum(1 for i in sub_iters if i > 20)} of {len(sub_iters)} "
                  "stages above 20."]
    lines += peer_table(table, scenes, fast)
    write_output_file(os.path.join(out_dir, "newton-benchmark.md"), "\n".join(lines) + "\n")


def geometric_mean(values):
    return math.exp(sum(math.log(v) for v in values) / len(values)) if values else float("nan")


def ratio_summary(pairs, hit_word, miss_word):
    """pairs: (ratio, measured). Measured ratios and lower bounds are counted and averaged apart."""
    hit = [r for r, h in pairs if h]
    miss = [r for r, h in pairs if not h]
    out = f"{len(hit)} of {len(pairs)} stages measured ({hit_word})"
    if hit:
        out += f", geometric mean {geometric_mean(hit):.3g}"
    out += f"; {len(miss)} lower bounds ({miss_word})"
    if miss:
        out += f", geometric mean >= {geometric_mean(miss):.3g}"
    return out + "."


def peer_table(table, scenes, fast):
    """Every other back-end's stage time over newton's: measured where the peer converged (the
    verdict), '>=' its whole stage time where it did not (it never got there within its budget)."""
    labels = sorted({lab for (_, _, lab) in table if lab != fast})
    if not labels:
        return []
    out = ["", f"## Every back-end against {fast}", "",
           f"Stage wall time of each back-end over {fast}'s, from the same run: a plain number where the back-end "
           "converged (the workbench's verdict), `>=` where it did not within its budget (its whole stage time: "
           "a lower bound).", "",
           "| scene | stage | " + " | ".join(labels) + " |", "|---|---|" + "---|" * len(labels)]
    pairs = {lab: [] for lab in labels}
    for sc in scenes:
        for st in STAGES:
            f = table.get((sc, st, fast))
            if not f:
                continue
            tf = float(f["wall_time_s"])
            cells = []
            for lab in labels:
                r = table.get((sc, st, lab))
                if not r or tf <= 0:
                    cells.append("n/a")
                    continue
                ratio = float(r["wall_time_s"]) / tf
                ok = r["status"] == "converged"
                pairs[lab].append((ratio, ok))
                cells.append(f"{ratio:.3g}" if ok else f">= {ratio:.3g}")
            out.append(f"| {sc} | {st} | " + " | ".join(cells) + " |")
    out += [""] + [f"- {lab}/{fast}: " + ratio_summary(pairs[lab], "converged", "did not converge")
                   for lab in labels if pairs[lab]]
    return out


def scaling_figure(scaling_dir, out_dir, label="newton"):
    runs = [r for r in read_runs(scaling_dir) if r["label"] == label]
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    lines = ["# Cost per Newton iteration against size", "",
             "| stage | edges | status | iterations | time (s) | time per iteration (s) | KKT residual |",
             "|---|---|---|---|---|---|---|"]
    for k, st in enumerate(STAGES[:2]):
        pts = sorted((int(r["edges"]), float(r["wall_time_s"]) / max(int(r["iterations"]), 1), r)
                     for r in runs if r["stage"] == st)
        if len(pts) < 2:
            continue
        n = np.array([p[0] for p in pts], float)
        t = np.array([p[1] for p in pts])
        slope = np.polyfit(np.log(n), np.log(t), 1)[0]
        ax.loglog(n, t, "o-", color=STRAND_COLOURS[k], label=f"stage {st}: slope {slope:.2f}")
        for e, tpi, r in pts:
            lines.append(f"| {st} | {e} | {r['status']} | {r['iterations']} | {float(r['wall_time_s']):.4g} | "
                         f"{tpi:.3g} | {float(r['kkt_residual']):.2g} |")
        lines.append(f"| {st} | slope | | | | {slope:.2f} | |")
    ax.set_xlabel("edges")
    ax.set_ylabel("wall time per Newton iteration (s)")
    ax.set_title("newton: one strand, stages I and II")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    save(fig, out_dir, "newton-scaling")
    write_output_file(os.path.join(out_dir, "newton-scaling.md"), "\n".join(lines) + "\n")
    return ["newton-scaling"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("study_dir", nargs="?", help="results folder of a study (case-study)")
    ap.add_argument("--work-precision", help="results folder of a tolerance-sweep study")
    ap.add_argument("--scaling", help="results folder of the scaling study (one strand, growing edge counts)")
    ap.add_argument("--scene", default="case-study-v1", help="scene of the convergence figures")
    ap.add_argument("--prefer", default="newton,ipopt-exact,ipopt-lbfgs",
                    help="back-ends whose shapes draw Figures 3 and 4, in order of preference")
    args = ap.parse_args()
    if args.scaling and not args.study_dir:  # the scaling study alone: its figure in its own folder
        made = scaling_figure(args.scaling, os.path.join(args.scaling, "figures"))
        print(f"figures in {os.path.join(args.scaling, 'figures')}: {', '.join(made)}; newton-scaling.md")
        return
    if not args.study_dir:
        ap.error("a study folder is needed")
    out_dir = os.path.join(args.study_dir, "figures")
    os.makedirs(out_dir, exist_ok=True)
    scenes = {}
    try:
        runs = read_runs(args.study_dir)
        histories = read_histories(args.study_dir)  # every iteration of every run: read once
    except (OSError, StudyTableError) as e:
        sys.exit(f"make_figures: {e}")
    for meta in sorted(os.listdir(os.path.join(args.study_dir, "runs"))):
        with open(os.path.join(args.study_dir, "runs", meta)) as f:
            m = json.load(f)
        if m["scene"] not in scenes and os.path.exists(m["scene_file"]):
            with open(m["scene_file"]) as f:
                scenes[m["scene"]] = json.load(f)
    if not runs:
        sys.exit(f"{args.study_dir}/runs.csv: no runs")
    made = []
    made += convergence_figures(histories, out_dir, args.scene)
    # Timing tables count each distinct stage problem once: the scenes that reused a stage are left out.
    timed = distinct_problems(runs)
    made += performance_profiles(timed, out_dir)
    time_to_target(timed, histories, out_dir)
    preferred = args.prefer.split(",")
    made += figure3(args.study_dir, out_dir, scenes, preferred)
    made += figure4(args.study_dir, out_dir, scenes, preferred)
    if args.work_precision:
        made += work_precision(args.work_precision, out_dir)
    newton_benchmark(timed, histories, out_dir)
    if args.scaling:
        made += scaling_figure(args.scaling, os.path.join(args.scaling, "figures"))
    meshes = write_meshes(args.study_dir, scenes)
    print(f"figures in {out_dir}: {', '.join(made)}; time-to-target.md, newton-benchmark.md; {meshes} OBJ meshes in "
          f"{os.path.join(args.study_dir, 'meshes')}")


if __name__ == "__main__":
    try:
        main()
    except OutputFileError as e:
        print(f"make_figures.py: {e}", file=sys.stderr)
        sys.exit(e.exit_code)
