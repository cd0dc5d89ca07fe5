#!/usr/bin/env python3
"""The stress report of issue 7, from the runs.csv files of the stress studies (`iss study`):
writes OUT/report.md (tables) and OUT/figures/*.png, and OUT/failures.csv (every stage that did
not converge).

Usage: scripts/stress/report.py [--out results/stress] [--include MD] RESULTS/STUDY/runs.csv [...]

A run is one (scene, back-end, options, edges, perturbation, seed) of a study; it succeeds when every
one of its stages converged by the workbench's verdict (status `converged`). The study of a
runs.csv is the name of its folder. Files written before perturbations existed have no
`perturbation` and `seed` columns: they read as 0 and 1.

Exits with status 2 and a message naming the file when an input is missing or malformed.
"""
import argparse
import csv
import math
import os
import re
import statistics
import sys
from collections import OrderedDict, defaultdict

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from output_file import OutputFileError, output_text, save_figure, write_output_file  # noqa: E402

STAGES = ["elastica", "twisted", "interlaced"]
ROMAN = {"elastica": "I", "twisted": "II", "interlaced": "III"}
REQUIRED = ["run", "scene", "solver", "label", "edges", "stage", "status", "iterations", "wall_time_s",
            "energy", "max_violation", "kkt_residual", "solver_message"]
NUMERIC = {"edges": int, "iterations": int, "wall_time_s": float, "energy": float, "max_violation": float,
           "kkt_residual": float, "perturbation": float, "seed": int}
STATUSES = {"converged", "max_iterations", "time_limit", "infeasible", "diverged", "failed"}
FEASIBILITY, STATIONARITY = 1e-9, 1e-10  # the verdict's defaults (include/iss/verdict.hpp)
OPTIMALITY = 1e-8  # a reference line in the KKT residual figure only: the residual does not decide


def plot_points(ax, np, pts, colour, label, jitter=None, open_size=6):
    """(x, y, converged) points of one back-end: filled when converged, open when not, joined by a
    line unless jittered (a jitter shifts every x by that much instead)."""
    if not pts:
        return
    pts = sorted(pts)
    xs = np.array([p[0] for p in pts], float)
    ys = np.array([p[1] for p in pts], float)
    ok = np.array([p[2] for p in pts])
    if jitter is not None:
        xs = xs + jitter
    else:
        ax.plot(xs, ys, "-", color=colour, lw=0.8, alpha=0.6)
    ax.plot(xs[ok], ys[ok], "o", color=colour, ms=4, label=label)
    ax.plot(xs[~ok], ys[~ok], "o", mfc="none", color=colour, ms=open_size)


class InputError(Exception):
    pass


def read_runs(path):
    """Rows of one runs.csv, with numbers parsed; raises InputError naming the file and the line."""
    if not os.path.isfile(path):
        raise InputError("%s: no such file (run the study first: scripts/run-stress.sh)" % path)
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            header = reader.fieldnames
            if not header:
                raise InputError("%s: empty file, expected the header of an iss study runs.csv" % path)
            missing = [c for c in REQUIRED if c not in header]
            if missing:
                raise InputError("%s: not an iss study runs.csv: missing column(s) %s" % (path, ", ".join(missing)))
            rows = []
            for r in reader:
                line = reader.line_num
                if None in r or any(v is None for v in r.values()):
                    raise InputError("%s: line %d: wrong number of fields" % (path, line))
                r.setdefault("perturbation", "0")
                r.setdefault("seed", "1")
                for k, conv in NUMERIC.items():
                    try:
                        r[k] = conv(r[k])
                    except ValueError:
                        raise InputError("%s: line %d: column %s: expected a number, got %r" % (path, line, k, r[k]))
                if r["stage"] not in STAGES:
                    raise InputError("%s: line %d: unknown stage %r" % (path, line, r["stage"]))
                if r["status"] not in STATUSES:
                    raise InputError("%s: line %d: unknown status %r" % (path, line, r["status"]))
                r["study"] = os.path.basename(os.path.dirname(os.path.abspath(path)))
                rows.append(r)
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise InputError("%s: cannot read: %s" % (path, e))
    if not rows:
        raise InputError("%s: no runs (header only)" % path)
    return rows


def group_runs(rows):
    """OrderedDict (study, run) -> {stage: row}, in file order."""
    runs = OrderedDict()
    for r in rows:
        runs.setdefault((r["study"], r["run"]), OrderedDict())[r["stage"]] = r
    return runs


def run_ok(stages):
    return all(s["status"] == "converged" for s in stages.values())


def first(stages):
    return next(iter(stages.values()))


def sweep_of(scene):
    """(sweep, parameter value, label) of a scene name, or None."""
    m = re.fullmatch(r"stress-(compression|twist|aspect)-(m?)(\d+)(?:p(\d+))?", scene)
    if m:
        v = float(m.group(3) + ("." + m.group(4) if m.group(4) else ""))
        return m.group(1), -v if m.group(2) else v
    m = re.fullmatch(r"stress-edges-(\d+)", scene)
    if m:
        return "edges", int(m.group(1))
    if scene == "stress-units-m":
        return "units", 1.0
    if scene == "stress-units-mm":
        return "units", 1000.0
    if scene == "case-study-v1":
        return "orders", "1>2>3"
    m = re.fullmatch(r"case-study-order-(\d)-(\d)-(\d)", scene)
    if m:
        return "orders", ">".join(m.groups())
    return None


SWEEPS = [("compression", "l_tar / l_init"), ("twist", "end twist (deg)"), ("edges", "edges"),
          ("aspect", "thickness / width"), ("units", "length unit (m = 1, mm = 1000)"), ("orders", "over/under order")]


def fmt(x, spec=".2g"):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    return format(x, spec)


def label_order(rows):
    seen = OrderedDict()
    for r in rows:
        seen.setdefault(r["label"], None)
    return list(seen)


def cell(stages):
    """Who converged, in one table cell: ✓, or the first stage that did not, with its status."""
    if run_ok(stages):
        return "✓"
    for st, r in stages.items():
        if r["status"] != "converged":
            return "✗ %s %s" % (ROMAN[st], r["status"])
    return "?"


def write_report(rows, inputs, out, include=()):
    runs = group_runs(rows)
    labels = label_order(rows)
    studies = list(OrderedDict((r["study"], None) for r in rows))
    md = []
    w = md.append
    w("# Stress report (issue 7)\n")
    w("Written by `scripts/stress/report.py` from %s. A run is one scene × back-end × edges × start "
      "perturbation × seed of a study; it **succeeds** when every one of its stages converged by the "
      "workbench's verdict (violation ≤ %g, stationarity measure ≤ %g, and not known to be a saddle: "
      "docs/verdict.md; from the returned point), never by the back-end's own claim. The relative KKT "
      "residual is shown for comparison; it does not decide. Budgets differ between studies (see "
      "`studies/stress/README.md`), so rates are given per study too.\n"
      % (", ".join("`%s`" % p for p in inputs), FEASIBILITY, STATIONARITY))
    for path in include:
        with open(path) as f:
            title = f.readline().lstrip("# ").strip()
        w("Also below: **%s**, its own section (from `%s`), with its runs counted there.\n" % (title, path))
    w("| study | runs | stage rows | back-ends |\n|---|---|---|---|")
    for s in studies:
        n = sum(1 for k in runs if k[0] == s)
        w("| %s | %d | %d | %s |" % (s, n, sum(1 for r in rows if r["study"] == s),
                                      ", ".join(label_order([r for r in rows if r["study"] == s]))))
    w("| **all** | %d | %d | %d |\n" % (len(runs), len(rows), len(labels)))

    # Per back-end.
    w("## Per back-end\n")
    w("Iterations and times are per stage row; violation and KKT are the largest over the stage rows.\n")
    w("| back-end | study | runs succeeded | I converged | II converged | III converged | iterations median / max "
      "| time (s) median / max | max violation | max KKT |")
    w("|---|---|---|---|---|---|---|---|---|---|")
    for lab in labels:
        for s in studies + [None]:
            rr = [r for r in rows if r["label"] == lab and (s is None or r["study"] == s)]
            if not rr or (s is None and len({r["study"] for r in rr}) < 2):
                continue
            ks = [k for k, st in runs.items() if first(st)["label"] == lab and (s is None or k[0] == s)]
            ok = sum(run_ok(runs[k]) for k in ks)
            per = []
            for st in STAGES:
                x = [r for r in rr if r["stage"] == st]
                per.append("%d / %d" % (sum(r["status"] == "converged" for r in x), len(x)) if x else "–")
            it = [r["iterations"] for r in rr]
            tm = [r["wall_time_s"] for r in rr]
            w("| %s | %s | %d / %d (%.0f%%) | %s | %s | %s | %g / %d | %.3g / %.3g | %s | %s |" % (
                lab if s is not None else "**%s**" % lab, s or "**all**", ok, len(ks), 100.0 * ok / len(ks), *per,
                statistics.median(it), max(it), statistics.median(tm), max(tm),
                fmt(max(r["max_violation"] for r in rr)), fmt(max(r["kkt_residual"] for r in rr))))
    w("")

    # Sweeps (unperturbed runs).
    w("## Sweeps: who converged\n")
    w("Unperturbed runs (perturbation 0) of every study. ✓: every stage converged; otherwise the first "
      "stage that did not (I, II, III) and its status.\n")
    for sweep, what in SWEEPS:
        cells = defaultdict(dict)
        for (study, run), st in runs.items():
            r0 = first(st)
            sw = sweep_of(r0["scene"])
            if not sw or sw[0] != sweep or r0["perturbation"] != 0:
                continue
            key = (sw[1], r0["edges"])
            cells[key].setdefault(r0["label"], cell(st))
        if not cells:
            continue
        labs = [l for l in labels if any(l in c for c in cells.values())]
        w("### %s (%s)\n" % (sweep, what))
        show_edges = sweep != "edges"
        w("| %s |%s %s |" % (what, " edges |" if show_edges else "", " | ".join(labs)))
        w("|---|%s%s" % ("---|" if show_edges else "", "---|" * len(labs)))
        for key in sorted(cells, key=lambda k: (str(type(k[0])), k[0], k[1])):
            v = "%g" % key[0] if isinstance(key[0], float) else str(key[0])
            w("| %s |%s %s |" % (v, " %d |" % key[1] if show_edges else "",
                                  " | ".join(cells[key].get(l, "") for l in labs)))
        w("")

    # Perturbation sweep.
    pert = [(k, st) for k, st in runs.items() if k[0] == "stress-perturbed" or first(st)["perturbation"] != 0]
    if pert:
        w("### perturbation (start perturbation amplitude: × ē for vertices, radians for angles)\n")
        w("Runs fully converged of the seeds run (amplitude 0 runs once), and the stages that failed (I, II, III). "
          "Stage I of the three case-study scenes (v1, v2, order 2>1>3) is the same problem (same strands, same "
          "seed, same start), so their stage I outcomes are one observation, not three.\n")
        tab = defaultdict(lambda: defaultdict(list))
        for (study, run), st in pert:
            r0 = first(st)
            tab[(r0["scene"], r0["perturbation"])][r0["label"]].append(st)
        labs = [l for l in labels if any(l in v for v in tab.values())]
        w("| scene | amplitude | %s |" % " | ".join(labs))
        w("|---|---|%s" % ("---|" * len(labs)))
        for key in sorted(tab):
            cs = []
            for l in labs:
                sts = tab[key].get(l, [])
                if not sts:
                    cs.append("")
                    continue
                ok = sum(run_ok(x) for x in sts)
                bad = defaultdict(int)
                for x in sts:
                    for stname, r in x.items():
                        if r["status"] != "converged":
                            bad[ROMAN[stname]] += 1
                            break
                cs.append("%d / %d%s" % (ok, len(sts), (" (" + ", ".join("%s ×%d" % kv for kv in sorted(bad.items())) + ")")
                                         if bad else ""))
            w("| %s | %g | %s |" % (key[0], key[1], " | ".join(cs)))
        w("")
        w("Energy spread: relative difference (E − E₀) / |E₀| between the last-stage energy E of each "
          "converged perturbed run and E₀ of the converged unperturbed run of the same scene and back-end, "
          "smallest and largest over the seeds (another equilibrium shows as a value far from 0; negative: "
          "a lower one).\n")
        w("| scene | back-end | amplitude | converged runs | min | max |\n|---|---|---|---|---|---|")
        base = {}
        for (study, run), st in pert:
            r0 = first(st)
            if r0["perturbation"] == 0 and run_ok(st):
                base[(r0["scene"], r0["label"])] = list(st.values())[-1]["energy"]
        spread = defaultdict(list)
        for (study, run), st in pert:
            r0 = first(st)
            b = base.get((r0["scene"], r0["label"]))
            if r0["perturbation"] != 0 and run_ok(st) and b is not None:
                spread[(r0["scene"], r0["label"], r0["perturbation"])].append(
                    (list(st.values())[-1]["energy"] - b) / max(abs(b), 1e-300))
        for key in sorted(spread):
            w("| %s | %s | %g | %d | %.2g | %.2g |" % (*key, len(spread[key]), min(spread[key]), max(spread[key])))
        w("")

    # Worst cases.
    failed = [(k, st) for k, st in runs.items() if not run_ok(st)]
    w("## Worst cases: the failures\n")
    w("%d of %d runs did not converge on every stage. For each, its first stage that did not converge "
      "(later stages start from that point); every non-converged stage row is in `failures.csv`. Sorted by "
      "study, then by KKT residual (largest first).\n" % (len(failed), len(runs)))
    w("| study | run | stage | status | back-end's exit | iterations | time (s) | violation | KKT | back-end's message |")
    w("|---|---|---|---|---|---|---|---|---|---|")

    def kkt_key(x):
        v = x["kkt_residual"]
        return -v if not math.isnan(v) else -math.inf

    worst = []
    for (study, run), st in failed:
        r = next(r for r in st.values() if r["status"] != "converged")
        worst.append(r)
    worst.sort(key=lambda r: (studies.index(r["study"]), kkt_key(r)))
    for r in worst:
        msg = r["solver_message"].replace("|", "/")
        w("| %s | %s | %s | %s | %s | %d | %.3g | %s | %s | %s |" % (
            r["study"], r["run"], ROMAN[r["stage"]], r["status"], r.get("solver_exit", ""), r["iterations"],
            r["wall_time_s"], fmt(r["max_violation"]), fmt(r["kkt_residual"]),
            msg[:100] + ("…" if len(msg) > 100 else "")))
    w("")
    for path in include:  # sections written by other scripts (the metamorphic suite)
        with open(path) as f:
            w(f.read().rstrip("\n") + "\n")
    w("## Figures\n")
    for f, what in FIGURES:
        w("- `figures/%s`: %s" % (f, what))
        w("\n  ![%s](figures/%s)\n" % (what, f))
    write_output_file(os.path.join(out, "report.md"), "\n".join(md) + "\n")
    with output_text(os.path.join(out, "failures.csv"), newline="") as f:
        cols = ["study", "run", "scene", "label", "edges", "perturbation", "seed", "stage", "status", "solver_exit",
                "iterations", "wall_time_s", "energy", "max_violation", "kkt_residual", "solver_message"]
        wr = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        wr.writeheader()
        for r in rows:
            if r["status"] != "converged":
                wr.writerow(r)
    return runs, labels, failed


FIGURES = [
    ("success_rate.png", "fraction of stage rows converged, per back-end and stage (every study)"),
    ("iterations_vs_sweep.png", "total iterations of a run against the sweep parameter (open markers: not converged)"),
    ("time_vs_edges.png", "wall time of a run (all stages) against the edge count"),
    ("residuals.png", "distributions of the final violation and KKT residual of every stage row, per back-end"),
    ("success_vs_perturbation.png", "runs fully converged and stages converged against the start perturbation"),
]


def draw(rows, runs, labels, figdir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    colours = {l: plt.get_cmap("tab10")(i % 10) for i, l in enumerate(labels)}

    # Success rate per back-end and stage.
    fig, ax = plt.subplots(figsize=(max(6, 1.2 * len(labels) + 2), 4))
    wbar = 0.8 / len(STAGES)
    for i, st in enumerate(STAGES):
        vals, ns = [], []
        for l in labels:
            x = [r for r in rows if r["label"] == l and r["stage"] == st]
            vals.append(sum(r["status"] == "converged" for r in x) / len(x) if x else np.nan)
            ns.append(len(x))
        pos = np.arange(len(labels)) + (i - 1) * wbar
        ax.bar(pos, vals, wbar, label="stage %s (%s)" % (ROMAN[st], st))
        for p, v, n in zip(pos, vals, ns):
            if n:
                ax.text(p, (v if not np.isnan(v) else 0) + 0.01, str(n), ha="center", va="bottom", fontsize=6)
    ax.set_xticks(np.arange(len(labels)))
    ax.set_xticklabels(labels, rotation=20)
    ax.set_ylim(0, 1.1)
    ax.set_ylabel("fraction converged (numbers: stage rows)")
    ax.legend(fontsize=8, loc="lower left")
    ax.set_title("Stress studies: stages converged per back-end")
    fig.tight_layout()
    save_figure(fig, os.path.join(figdir, "success_rate.png"), dpi=120)
    plt.close(fig)

    # Iterations vs sweep parameter.
    numeric = ["compression", "twist", "edges", "aspect", "perturbation"]
    fig, axes = plt.subplots(1, len(numeric), figsize=(4 * len(numeric), 3.6))
    for ax, sweep in zip(axes, numeric):
        for l in labels:
            pts = []
            for (study, run), st in runs.items():
                r0 = first(st)
                if r0["label"] != l:
                    continue
                if sweep == "perturbation":
                    if study != "stress-perturbed":
                        continue
                    x = r0["perturbation"]
                else:
                    sw = sweep_of(r0["scene"])
                    if not sw or sw[0] != sweep or r0["perturbation"] != 0:
                        continue
                    x = sw[1]
                pts.append((x, sum(r["iterations"] for r in st.values()), run_ok(st)))
            # Seeds of one amplitude: jittered apart, not joined.
            jitter = (labels.index(l) - len(labels) / 2) * 0.004 if sweep == "perturbation" else None
            plot_points(ax, np, pts, colours[l], l, jitter=jitter, open_size=6)
        ax.set_title(sweep)
        ax.set_xlabel({"compression": "l_tar / l_init", "twist": "end twist (deg)", "edges": "edges",
                       "aspect": "thickness / width", "perturbation": "amplitude"}[sweep])
        if sweep in ("edges", "aspect"):
            ax.set_xscale("log")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("iterations (all stages of a run)")
    handles, names = [], []
    for ax in axes:
        for h, n in zip(*ax.get_legend_handles_labels()):
            if n not in names:
                handles.append(h), names.append(n)
    fig.legend(handles, names, loc="upper center", ncol=len(names), fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 0.9))
    save_figure(fig, os.path.join(figdir, "iterations_vs_sweep.png"), dpi=120)
    plt.close(fig)

    # Time vs edges.
    fig, ax = plt.subplots(figsize=(6, 4))
    for l in labels:
        pts = []
        for (study, run), st in runs.items():
            r0 = first(st)
            sw = sweep_of(r0["scene"])
            if r0["label"] == l and sw and sw[0] == "edges" and r0["perturbation"] == 0:
                # Stages I and II only: the large strands stop there, and one strand's stage III is a carry.
                t = sum(r["wall_time_s"] for s, r in st.items() if s != "interlaced")
                pts.append((r0["edges"], t, run_ok(st)))
        plot_points(ax, np, pts, colours[l], l, open_size=7)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("edges (one strand, 45° end twist)")
    ax.set_ylabel("wall time, stages I + II (s)")
    ax.set_title("Time against edges (open: not converged)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, os.path.join(figdir, "time_vs_edges.png"), dpi=120)
    plt.close(fig)

    # Violation and KKT distributions (empirical CDFs of log10).
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, col, thr, name in [(axes[0], "max_violation", FEASIBILITY, "final max violation"),
                               (axes[1], "kkt_residual", OPTIMALITY, "final relative KKT residual")]:
        for l in labels:
            v = np.array([r[col] for r in rows if r["label"] == l], float)
            v = np.where(np.isnan(v), 1e20, v)  # non-finite: off the right end
            v = np.log10(np.clip(v, 1e-18, 1e20))
            v.sort()
            ax.step(v, np.arange(1, len(v) + 1) / len(v), where="post", color=colours[l], label=l)
        ax.axvline(math.log10(thr), color="k", ls="--", lw=0.8)
        ax.set_xlabel("log10 %s (dashed: verdict threshold)" % name)
        ax.set_ylabel("fraction of stage rows ≤ x")
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=8, loc="lower right")
    fig.suptitle("Distributions of the final residuals, every stage row of every study")
    fig.tight_layout()
    save_figure(fig, os.path.join(figdir, "residuals.png"), dpi=120)
    plt.close(fig)

    # Success vs perturbation.
    fig, ax = plt.subplots(figsize=(6, 4))
    pert = [(k, st) for k, st in runs.items() if k[0] == "stress-perturbed"]
    if pert:
        for l in labels:
            by = defaultdict(list)
            for (study, run), st in pert:
                if first(st)["label"] == l:
                    by[first(st)["perturbation"]].append(st)
            if not by:
                continue
            amps = sorted(by)
            ax.plot(amps, [sum(run_ok(x) for x in by[a]) / len(by[a]) for a in amps], "o-", color=colours[l],
                    label="%s: runs" % l)
            for st_name, ls in [("elastica", ":"), ("interlaced", "--")]:
                fr = []
                for a in amps:
                    rr = [x[st_name] for x in by[a] if st_name in x]
                    fr.append(sum(r["status"] == "converged" for r in rr) / len(rr) if rr else np.nan)
                ax.plot(amps, fr, ls, color=colours[l], lw=0.9, label="%s: stage %s" % (l, ROMAN[st_name]))
        ax.set_xlabel("start perturbation amplitude (× ē, radians)")
        ax.set_ylabel("fraction converged")
        ax.set_ylim(-0.05, 1.05)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
        ax.set_title("Success against start perturbation (6 scenes × 5 seeds)")
    else:
        ax.text(0.5, 0.5, "no stress-perturbed study among the inputs", ha="center", va="center")
        ax.set_axis_off()
    fig.tight_layout()
    save_figure(fig, os.path.join(figdir, "success_vs_perturbation.png"), dpi=120)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", help="runs.csv files of stress studies")
    ap.add_argument("--out", default="results/stress", help="folder for report.md, failures.csv and figures/")
    ap.add_argument("--no-figures", action="store_true", help="tables only")
    ap.add_argument("--include", action="append", default=[], metavar="MD",
                    help="a Markdown section to include before the figures (scripts/stress/metamorphic.py's)")
    a = ap.parse_args()
    try:
        rows = []
        for p in a.runs:
            rows += read_runs(p)
    except InputError as e:
        print("report.py: %s" % e, file=sys.stderr)
        return 2
    seen = set()
    for r in rows:
        key = (r["study"], r["run"], r["stage"])
        if key in seen:
            print("report.py: run %s of study %s, stage %s, appears twice (the same runs.csv given twice?)"
                  % (r["run"], r["study"], r["stage"]), file=sys.stderr)
            return 2
        seen.add(key)
    try:
        os.makedirs(a.out, exist_ok=True)
    except OSError as e:
        print("report.py: --out %s: cannot make the folder: %s" % (a.out, e.strerror), file=sys.stderr)
        return 2
    try:
        runs, labels, failed = write_report(rows, a.runs, a.out, a.include)
        if not a.no_figures:
            figdir = os.path.join(a.out, "figures")
            os.makedirs(figdir, exist_ok=True)
            draw(rows, runs, labels, figdir)
    except OutputFileError as e:
        print("report.py: %s" % e, file=sys.stderr)
        return e.exit_code
    ok = len(runs) - len(failed)
    print("report: %d runs, %d succeeded (%.1f%%), %d failed: %s" % (
        len(runs), ok, 100.0 * ok / len(runs), len(failed), os.path.join(a.out, "report.md")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
