#!/usr/bin/env python3
"""Compares every twin of the metamorphic suite with its base (scripts/make-metamorphic-scenes.py,
docs/metamorphic.md), back-end by back-end and stage by stage, and the two exact back-ends with each
other on every scene; writes the report section and a CSV of every finding.

    scripts/stress/metamorphic.py --manifest studies/stress/metamorphic/manifest.json \\
        [--out results/stress] [--iss build/iss] RESULTS/STUDY [...]

RESULTS/STUDY: folders written by `iss study` (runs.csv and results/<run>.json). Statuses, energies
and shapes are read from the result files, never assumed. Writes OUT/metamorphic.md (included by
scripts/stress/report.py into report.md) and OUT/metamorphic-findings.csv. Standard library only.

Agreement, stated before the suite was run: two converged results of the same stage agree when
  energy      |E_twin / s - E_base| <= 1e-7 |E_base|      (s: the twin's energy scale, 1000 in mm)
  vertices    max |x_twin -> base - x_base| <= 1e-5 x the strand's length
  directors   max |d_twin -> base - d_base| <= 1e-4
after the twin's shape is mapped back onto the base's (the inverse transform). The verdict asks a
violation <= 1e-9 and a relative KKT residual <= 1e-8 of each point, and two points that pass it near
the same minimum differ by orders of magnitude less (rounding: 1e-14 on the case study); another
equilibrium differs by orders of magnitude more (millimetres to decimetres, 1e-3 of the energy and up).
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
from collections import OrderedDict, defaultdict

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from output_file import OutputFileError, output_text, write_output_file  # noqa: E402

TOL_ENERGY, TOL_VERTEX, TOL_DIRECTOR = 1e-7, 1e-5, 1e-4
STAGES = ["elastica", "twisted", "interlaced"]
ROMAN = {"elastica": "I", "twisted": "II", "interlaced": "III"}
EXACT = ["newton", "ipopt-exact"]


class InputError(Exception):
    pass


def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        raise InputError("%s: cannot read: %s" % (path, e))


def read_study(folder):
    """{(scene, label): result path} of one study folder."""
    runs_csv = os.path.join(folder, "runs.csv")
    if not os.path.isfile(runs_csv):
        raise InputError("%s: no runs.csv (run the study first)" % folder)
    out = OrderedDict()
    with open(runs_csv, newline="") as f:
        for r in csv.DictReader(f):
            out[(r["scene"], r["label"])] = os.path.join(folder, "results", r["run"] + ".json")
    return out


class Results:
    """Result files, read once each: {stage: (status, energy, kkt, violation, {id: (V, D)})}."""

    def __init__(self):
        self.cache = {}

    def get(self, path):
        if path not in self.cache:
            j = read_json(path)
            stages = {}
            for st in j["stages"]:
                shapes = {s["id"]: (s["vertices"], s["directors"]) for s in st["strands"]}
                stages[st["stage"]] = (st["status"], num(st["energy"]["total"]), num(st["kkt_residual"]),
                                       num(st["max_constraint_violation"]), shapes)
            self.cache[path] = stages
        return self.cache[path]


def num(x):
    return math.nan if x is None else float(x)


def rot(phi_deg, v):
    c, s = math.cos(math.radians(phi_deg)), math.sin(math.radians(phi_deg))
    return [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]


def to_base(twin, sid, V, D):
    """The twin's vertices and directors of strand sid mapped onto the base scene."""
    k = twin["kind"]
    if k == "rotate":
        t = twin["translation"]
        V = [rot(-twin["rotation_deg"], [v[0] - t[0], v[1] - t[1], v[2] - t[2]]) for v in V]
        D = [rot(-twin["rotation_deg"], d) for d in D]
    elif k == "units":
        V = [[x / twin["length_scale"] for x in v] for v in V]
    elif k == "reverse" and sid == twin["strand"]:
        V = V[::-1]
        D = [[-x for x in d] for d in D[::-1]]
    elif k == "mirror":
        V = [[-v[0], v[1], v[2]] for v in V]
        D = [[d[0], -d[1], -d[2]] for d in D]  # -M d, M = diag(-1, 1, 1)
    return V, D


def shape_difference(a, b, lengths):
    """(largest vertex distance / strand length, largest director difference) over the strands."""
    dv = dd = 0.0
    for sid, (Va, Da) in a.items():
        if sid not in b or len(b[sid][0]) != len(Va):
            return math.inf, math.inf
        Vb, Db = b[sid]
        L = lengths.get(sid, 1.0)
        dv = max(dv, max(math.dist(p, q) for p, q in zip(Va, Vb)) / L)
        dd = max(dd, max(math.dist(p, q) for p, q in zip(Da, Db)))
    return dv, dd


def strand_lengths(scene_path):
    sc = read_json(scene_path)
    return {s["id"]: float(s["length"]) for s in sc["strands"]}


def agree(rel_e, dv, dd):
    return rel_e <= TOL_ENERGY and dv <= TOL_VERTEX and dd <= TOL_DIRECTOR


def compare(manifest, suite_dir, studies, iss=None, check_limit=200):
    """Every comparison: twin against base (same back-end) and newton against ipopt-exact (same scene)."""
    runs = {}
    for folder in studies:
        runs.update(read_study(folder))
    labels = list(OrderedDict((lab, None) for (_, lab) in runs))
    res = Results()
    lengths = {}

    def length_of(scene):
        if scene not in lengths:
            lengths[scene] = strand_lengths(os.path.join(suite_dir, "scenes", scene + ".json"))
        return lengths[scene]

    twin_rows, cross_rows = [], []
    for tw in manifest["twins"]:
        for lab in labels:
            kb, kt = (tw["base"], lab), (tw["twin"], lab)
            if kb not in runs or kt not in runs:
                continue
            B, T = res.get(runs[kb]), res.get(runs[kt])
            for st in STAGES:
                if st not in B or st not in T:
                    continue
                sb, eb, kkb, vb, shb = B[st]
                s_t, et, kkt, vt, sht = T[st]
                row = {"kind": tw["kind"], "exact": tw["exact"], "label": lab, "stage": st, "base": tw["base"],
                       "twin": tw["twin"], "base_status": sb, "twin_status": s_t, "base_energy": eb,
                       "twin_energy": et / tw["energy_scale"], "base_kkt": kkb, "twin_kkt": kkt,
                       "base_file": tw["base_file"], "twin_file": tw["twin_file"]}
                if sb == "converged" and s_t == "converged":
                    mapped = {sid: to_base(tw, sid, V, D) for sid, (V, D) in sht.items()}
                    row["rel_energy"] = abs(row["twin_energy"] - eb) / max(abs(eb), 1e-300)
                    row["dv"], row["dd"] = shape_difference(shb, mapped, length_of(tw["base"]))
                    row["verdict"] = "agree" if agree(row["rel_energy"], row["dv"], row["dd"]) else "disagree"
                elif sb == "converged" or s_t == "converged":
                    row["verdict"] = "status differs"
                else:
                    row["verdict"] = "neither converged"
                twin_rows.append(row)
    scenes = OrderedDict((s, None) for (s, _) in runs)
    for scene in scenes:
        if not all((scene, lab) in runs for lab in EXACT):
            continue
        A, B = res.get(runs[(scene, EXACT[0])]), res.get(runs[(scene, EXACT[1])])
        for st in STAGES:
            if st not in A or st not in B:
                continue
            if A[st][0] != "converged" or B[st][0] != "converged":
                continue
            rel = abs(A[st][1] - B[st][1]) / max(abs(A[st][1]), 1e-300)
            dv, dd = shape_difference(A[st][4], B[st][4], length_of(scene))
            cross_rows.append({"scene": scene, "stage": st, "energy_a": A[st][1], "energy_b": B[st][1],
                               "kkt_a": A[st][2], "kkt_b": B[st][2], "rel_energy": rel, "dv": dv, "dd": dd,
                               "verdict": "agree" if agree(rel, dv, dd) else "disagree",
                               "file": "scenes/%s.json" % scene, "runs": (runs[(scene, EXACT[0])], runs[(scene, EXACT[1])])})
    checks = {}  # result path -> ("passed" or why not, {stage: minimum / SADDLE / degenerate})
    if iss:
        def check(scene_file, path):
            if path not in checks:
                p = subprocess.run([iss, "check", "--curvature", os.path.join(suite_dir, scene_file), path],
                                   capture_output=True, text=True)
                what = {}
                for line in p.stdout.splitlines():
                    parts = line.split()
                    if len(parts) > 3 and parts[1] == "reduced" and parts[0] in STAGES:
                        what[parts[0]] = line.rsplit(": ", 1)[1].replace("strict local minimum", "minimum")
                checks[path] = ("passed" if p.returncode == 0 else "FAILED (exit %d)" % p.returncode, what)
            return checks[path]
        # The first check_limit contradicted pairs of each kind (each check solves a dense eigenproblem).
        for r in [r for r in cross_rows if r["verdict"] == "disagree"][:check_limit]:
            r["check_a"], r["check_b"] = (check(r["file"], path) for path in r["runs"])
        for r in [r for r in twin_rows if r["verdict"] == "disagree" and r["exact"] and r["label"] in EXACT][:check_limit]:
            r["check_base"] = check(r["base_file"], runs[(r["base"], r["label"])])
            r["check_twin"] = check(r["twin_file"], runs[(r["twin"], r["label"])])
    status_counts = {}
    for (scene, lab), path in runs.items():
        c = status_counts.setdefault(lab, {"runs": 0, "all": 0})
        stages = res.get(path)
        c["runs"] += 1
        c["all"] += all(v[0] == "converged" for v in stages.values())
        for st, v in stages.items():
            c[st] = c.get(st, 0) + (v[0] == "converged")
    return labels, twin_rows, cross_rows, checks, len(runs), status_counts


def second(check, stage):
    """The second-order class of a stage from `iss check --curvature`, or "not run"."""
    return "not run" if not check else check[1].get(stage, "n/a")


def g(x, spec=".2g"):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def write_section(manifest, suite_dir, labels, twin_rows, cross_rows, checks, nruns, status_counts, out, check_limit=200):
    md = []
    w = md.append
    w("## Metamorphic suite (issue 18)\n")
    w("Written by `scripts/stress/metamorphic.py` from the scenes of `%s` (`%s`; scene files regenerate "
      "bit for bit from the seed, so every file named below can be re-run, e.g. `build/iss solve %s/FILE "
      "--solver newton`), %d runs in all (%d base scenes, %d twins). docs/metamorphic.md derives each "
      "transform's correspondence. Statuses, energies and shapes are read from the result files.\n"
      % (os.path.relpath(suite_dir), manifest["command"], os.path.relpath(suite_dir), nruns, manifest["bases"],
         len(manifest["twins"])))
    w("Agreement of two converged results: energy within %g relative, vertices within %g × the strand's "
      "length, directors within %g, after the twin's shape is mapped back onto the base's. A twin is *exact* "
      "when the pipeline's start is also the image of the base's (every twin but a reversal whose twist is "
      "not a multiple of 180°: then only the problem is the same, and a strand with several equilibria may "
      "end on another one).\n" % (TOL_ENERGY, TOL_VERTEX, TOL_DIRECTOR))

    w("### Statuses\n")
    w("Stages converged by the workbench's verdict, of every run of the suite (bases and twins).\n")
    w("| back-end | runs | all stages converged | I converged | II converged | III converged |")
    w("|---|---|---|---|---|---|")
    for lab in labels:
        st = status_counts.get(lab)
        if st:
            w("| %s | %d | %d | %s |" % (lab, st["runs"], st["all"], " | ".join(
                "%d" % st.get(s, 0) for s in STAGES)))
    w("")

    def count(rows, **kw):
        return sum(1 for r in rows if all(r[k] == v for k, v in kw.items()))

    w("### Twins against their base, per back-end\n")
    w("Stage rows: one per twin, back-end and stage. *Status differs*: one of the two converged and the other "
      "did not (the verdict near its rounding floor can tell a rotated copy apart; not a contradiction, but "
      "listed in `metamorphic-findings.csv`).\n")
    w("| back-end | twin | exact | stage rows | both converged | agree | **disagree** | status differs | neither converged |")
    w("|---|---|---|---|---|---|---|---|---|")
    for lab in labels:
        for kind in ["rotate", "units", "permute", "reverse", "mirror"]:
            for exact in (True, False):
                rr = [r for r in twin_rows if r["label"] == lab and r["kind"] == kind and r["exact"] == exact]
                if not rr:
                    continue
                both = [r for r in rr if r["verdict"] in ("agree", "disagree")]
                w("| %s | %s | %s | %d | %d | %d | **%d** | %d | %d |" % (
                    lab, kind, "yes" if exact else "no", len(rr), len(both), count(rr, verdict="agree"),
                    count(rr, verdict="disagree"), count(rr, verdict="status differs"),
                    count(rr, verdict="neither converged")))
    w("")
    agreeing = [r for r in twin_rows if r["verdict"] == "agree"]
    if agreeing:
        w("Largest differences among agreeing pairs (the margin to the tolerances): energy %s, vertices %s, "
          "directors %s.\n" % (g(max(r["rel_energy"] for r in agreeing)), g(max(r["dv"] for r in agreeing)),
                               g(max(r["dd"] for r in agreeing))))
    dis = [r for r in twin_rows if r["verdict"] == "disagree"]
    first = OrderedDict()  # (twin, back-end) -> its first disagreeing stage
    for r in dis:
        first.setdefault((r["twin"], r["label"]), r)
    w("### Every disagreement of a twin with its base (%d stage rows, %d twin runs)\n" % (len(dis), len(first)))
    if first:
        w("One row per twin and back-end, at its first disagreeing stage (later stages start from it; every stage "
          "row is in `metamorphic-findings.csv`). The twin's file is `scenes/TWIN.json`, its base's `scenes/BASE.json` "
          "(BASE: the name up to the first '-'); re-run both with the back-end named. Exact: the same start, so the "
          "same path in exact arithmetic.\n")
        w("| twin | back-end | exact | stage | E base (J) | E twin (J) | Δx / L | Δd | second order base / twin |")
        w("|---|---|---|---|---|---|---|---|---|")
        for r in first.values():
            w("| %s | %s | %s | %s | %.10g | %.10g | %s | %s | %s / %s |" % (
                r["twin"], r["label"], "yes" if r["exact"] else "no", ROMAN[r["stage"]], r["base_energy"],
                r["twin_energy"], g(r["dv"]), g(r["dd"]), second(r.get("check_base"), r["stage"]),
                second(r.get("check_twin"), r["stage"])))
    w("")
    w("### newton against ipopt-exact on the same scene\n")
    cd = [r for r in cross_rows if r["verdict"] == "disagree"]
    w("Stages that both exact back-ends call converged: %d; they agree on %d and **disagree on %d**. A "
      "disagreement is a `converged` contradicted by the other exact back-end: either one of them is a false "
      "`converged`, or the stage has two equilibria that both pass the verdict (`iss check` below re-derives "
      "each file's verdict from its vertices and directors alone).\n" % (len(cross_rows), len(cross_rows) - len(cd), len(cd)))
    if cd:
        w("One row per scene, at its first contradicted stage (every stage row is in `metamorphic-findings.csv`); "
          "the file is `scenes/SCENE.json`.\n")
        w("| scene | stage | E newton (J) | E ipopt-exact (J) | Δx / L | KKT newton / ipopt-exact | iss check newton / ipopt-exact | second order newton / ipopt-exact |")
        w("|---|---|---|---|---|---|---|---|")
        shown = set()
        for r in cd:
            if r["scene"] in shown:
                continue
            shown.add(r["scene"])
            ca, cb = r.get("check_a", ("not run", {})), r.get("check_b", ("not run", {}))
            w("| %s | %s | %.10g | %.10g | %s | %s / %s | %s / %s | %s / %s |" % (
                r["scene"], ROMAN[r["stage"]], r["energy_a"], r["energy_b"], g(r["dv"]), g(r["kkt_a"]), g(r["kkt_b"]),
                ca[0], cb[0], second(ca, r["stage"]), second(cb, r["stage"])))
    w("")
    contradicted = [(r.get("check_base"), r.get("check_twin"), r["stage"]) for r in dis
                    if r["exact"] and r["label"] in EXACT] + [(r.get("check_a"), r.get("check_b"), r["stage"]) for r in cd]
    both_min = sum(1 for a, b, st in contradicted if second(a, st) == "minimum" and second(b, st) == "minimum")
    checked = [(a, b, st) for a, b, st in contradicted if a and b]
    unchecked = len(contradicted) - len(checked)
    false_conv = len(checked) - both_min
    w("**Contradicted `converged` results of newton and ipopt-exact** (a converged stage contradicted by an exact "
      "twin or by the other exact back-end): %d pairs. Second order (`iss check --curvature`, the Hessian of the "
      "Lagrangian on the constraints' null space): in %d both end points are strict local minima, i.e. the stage has "
      "two stable equilibria and both answers are right (which one a solver reaches depends on rounding: the path "
      "crosses unstable shapes on the way); in %d at least one end point is a saddle or degenerate, which the "
      "first-order verdict cannot tell from a minimum: **%d false `converged`** among the %d pairs checked%s.\n"
      % (len(contradicted), both_min, false_conv, false_conv, len(checked),
         "" if not unchecked else " (%d more pairs were not checked: the first %d of each kind are; "
         "`--check-limit` sets it)" % (unchecked, check_limit)))
    text = "\n".join(md) + "\n"
    write_output_file(os.path.join(out, "metamorphic.md"), text)
    # Scene files are scenes/NAME.json; numbers to 7 digits keep the file small and still tell apart
    # what the tolerances tell apart.
    cols = ["kind", "exact", "label", "stage", "base", "twin", "verdict", "base_status", "twin_status", "base_energy",
            "twin_energy", "rel_energy", "dv", "dd", "base_kkt", "twin_kkt"]

    def short(r):
        return {k: ("%.7g" % v if isinstance(v, float) else v) for k, v in r.items()}

    with output_text(os.path.join(out, "metamorphic-findings.csv"), newline="") as f:
        wr = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
        wr.writeheader()
        for r in twin_rows:
            if r["verdict"] in ("disagree", "status differs"):
                wr.writerow(short(r))
        for r in cd:  # newton against ipopt-exact: base = twin = the scene, base_* newton's, twin_* ipopt-exact's
            wr.writerow(short(dict(kind="newton vs ipopt-exact", exact=True, label="", stage=r["stage"], base=r["scene"],
                                   twin=r["scene"], verdict="disagree", base_status="converged", twin_status="converged",
                                   base_energy=r["energy_a"], twin_energy=r["energy_b"], rel_energy=r["rel_energy"],
                                   dv=r["dv"], dd=r["dd"], base_kkt=r["kkt_a"], twin_kkt=r["kkt_b"])))
    return len(dis), len(cd), false_conv


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("studies", nargs="+", help="results folders of the metamorphic studies")
    ap.add_argument("--manifest", required=True)
    ap.add_argument("--out", default="results/stress")
    ap.add_argument("--iss", help="the iss binary, to re-check contradicted result files (iss check --curvature)")
    ap.add_argument("--check-limit", type=int, default=200,
                    help="contradicted pairs of each kind (twins, newton against ipopt-exact) to re-check")
    a = ap.parse_args()
    try:
        manifest = read_json(a.manifest)
        suite = os.path.dirname(os.path.abspath(a.manifest))
        labels, twin_rows, cross_rows, checks, nruns, status_counts = compare(manifest, suite, a.studies, a.iss, a.check_limit)
        os.makedirs(a.out, exist_ok=True)
        dis, cd, fc = write_section(manifest, suite, labels, twin_rows, cross_rows, checks, nruns, status_counts, a.out, a.check_limit)
    except InputError as e:
        print("metamorphic.py: %s" % e, file=sys.stderr)
        return 2
    except OutputFileError as e:
        print("metamorphic.py: %s" % e, file=sys.stderr)
        return e.exit_code
    print("metamorphic: %d runs, %d twin stage rows, %d disagreements, %d newton/ipopt-exact contradictions: %s"
          % (nruns, len(twin_rows), dis, cd, os.path.join(a.out, "metamorphic.md")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
