#!/usr/bin/env python3
"""The metamorphic stress suite (issue 18): random scenes and their transformed twins, whose answers
are known to be the same, and the studies that run them. Deterministic from --seed (Python's
random.Random, whose sequence for a seed is fixed across versions), standard library only: the
scenes are not committed, this script makes the same bytes again.

    python3 scripts/make-metamorphic-scenes.py [--seed 18] [--bases 900] [--peer-bases 2]
        [--out studies/stress/metamorphic]

writes OUT/scenes/bNNNN.json (a base) and bNNNN-KIND.json (its twins), OUT/manifest.json (for
every twin: its base, the transform and how to map its shapes and energies back onto the base's,
scripts/stress/metamorphic.py), OUT/metamorphic.json (newton and ipopt-exact on every scene) and
OUT/metamorphic-peers.json (the other back-ends, with a stated budget, on the first --peer-bases
bases and their twins; base b0000 is the case study's variant 1).

Base scenes: 1 to 4 strands of 3 to 8 m, span / length 0.45 to 0.9, supports up to 0.2 m off the
horizontal, 12 to 30 edges, sections 50 to 300 mm wide with thickness / width 0.01 to 0.15, E 5 to
15 GPa, nu 0.2 to 0.4, either torsion model, twists at either end; strands through one common point
in plan, crossing there (2 or more strands) in a random order with a random offset, the handle at
about the height the strands' start arches have there.

Twins (docs/metamorphic.md derives each correspondence from the model's conventions):
  rotate   the whole scene turned in plan about the origin by a random angle and moved by up to 50 m
  units    every length x 1000 (m -> mm), E x 1e-6 (Pa -> MPa): energies x 1e3 (N mm), shapes x 1000
  permute  the strands listed in another order (scenes of 2 strands or more)
  reverse  one strand that is no overlap's top strand: start <-> end, twist_start' = -twist_end,
           twist_end' = -twist_start; its vertex i is the base's n - i, its director j is minus the
           base's n - 1 - j
  mirror   reflected in the plane x = 0 (x -> -x) with both twists negated (a mirror turns a right-
           handed twist into a left-handed one); directors map to minus their mirror image; the
           over/under order is kept (a mirror in a vertical plane keeps up and down)
A twin is `exact` when the pipeline's start is the image of the base's start too, so the same
solver path is expected, not only the same problem: every twin but a reversal whose twist
(twist_end - twist_start) is not a multiple of 180 degrees (stage II then closes the remainder at
the other end of the strand). Twists whose remainder is 90 degrees are not generated: the start's
rounding of T / 180 to the nearest integer breaks that tie upwards for +90 and -90 alike, so a
mirror would not start from the mirror image.
"""
import argparse
import json
import math
import os
import random
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from output_file import OutputFileError, write_output_file  # noqa: E402

EXACT_PAIR = [{"name": "newton", "options": {"max_iter": 200, "time_limit_s": 10}},
              {"name": "ipopt-exact", "options": {"max_iter": 500, "time_limit_s": 10}}]
# The peers: each library's documented defaults (the registry's), a budget that lets the quasi-Newton
# and augmented-Lagrangian methods go on for thousands of iterations on these small scenes, and a
# time limit per stage that bounds the suite.
PEER_BUDGET = {"max_iter": 3000, "time_limit_s": 3}
PEERS = ["ipopt-lbfgs", "nlopt-slsqp", "nlopt-auglag", "ceres-al", "ceres-penalty", "gsl-al"]
KINDS = ["rotate", "units", "permute", "reverse", "mirror"]


def r6(x):
    """Numbers rounded to 9 significant digits: short files, and inputs a twin transforms exactly
    enough (the transforms themselves round once more)."""
    return float("%.9g" % x)


def arch(span, length, n):
    """The pipeline's stage I start (core/stages.cpp, elastica_start): a regular polygon of n edges of
    length length / n over the chord, as (along, up) coordinates of its n + 1 vertices."""
    eb = length / n

    def span_of(g):
        return n * eb if g == 0 else eb * math.sin(n * g / 2) / math.sin(g / 2)

    lo, hi = 0.0, 2 * math.pi / n
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if span_of(mid) > span:
            lo = mid
        else:
            hi = mid
    g = 0.5 * (lo + hi)
    pts, x, z = [], 0.0, 0.0
    for i in range(n + 1):
        pts.append((x, z))
        a = 0.5 * (n - 1) * g - i * g
        x += eb * math.cos(a)
        z += eb * math.sin(a)
    return pts


def twists(rng):
    """(twist_start_deg, twist_end_deg): often 0 at the start; the difference a multiple of 180 in
    about a third of the strands; never a remainder within 2 degrees of 90 (see the docstring)."""
    ts = 0.0 if rng.random() < 0.5 else round(rng.uniform(-90, 90), 1)
    while True:
        if rng.random() < 0.33:
            te = ts + 180.0 * rng.choice([-2, -1, 0, 1, 2])
        else:
            te = round(rng.uniform(-270, 270), 1)
        rem = (te - ts) % 180.0
        if abs(rem - 90.0) > 2.0:
            return ts, te


def base_scene(rng, name):
    ns = rng.choices([1, 2, 3, 4], weights=[30, 35, 25, 10])[0]
    theta0 = rng.uniform(0, 180)
    strands, heights = [], []
    for k in range(ns):
        while True:
            length = rng.uniform(3.0, 8.0)
            span = length * rng.uniform(0.45, 0.9)
            edges = rng.randint(12, 30)
            u = rng.uniform(0.35, 0.65)  # where the common point lies along the chord
            # The handle must be well inside the strand (scene validation wants more than one edge
            # length from the supports in plan; the crossing needs its nearest vertex unclamped).
            if min(u, 1 - u) * span >= 3.0 * length / edges:
                break
        ang = math.radians(theta0 + k * 180.0 / ns + rng.uniform(-15, 15))
        c = (math.cos(ang), math.sin(ang))
        z0, z1 = rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)
        start = [-u * span * c[0], -u * span * c[1], z0]
        end = [(1 - u) * span * c[0], (1 - u) * span * c[1], z1]
        pts = arch(span, length, edges)
        near = min(range(len(pts)), key=lambda i: abs(pts[i][0] - u * span))
        heights.append(z0 + (z1 - z0) * u + pts[near][1])
        width = rng.uniform(0.05, 0.3)
        ts, te = twists(rng)
        strands.append({
            "id": "s%d" % (k + 1),
            "start": [r6(x) for x in start], "end": [r6(x) for x in end], "length": r6(length),
            "edges": edges, "twist_start_deg": ts, "twist_end_deg": te,
            "material": {"E": r6(rng.uniform(5e9, 15e9)), "nu": r6(rng.uniform(0.2, 0.4)), "width": r6(width),
                         "thickness": r6(width * rng.uniform(0.01, 0.15)),
                         "torsion": rng.choice(["thin-strip", "saint-venant"])},
        })
    crossings = []
    if ns >= 2:
        members = rng.sample([s["id"] for s in strands], rng.randint(2, ns))
        idx = [int(m[1:]) - 1 for m in members]
        crossings.append({"handle": [r6(rng.uniform(-0.05, 0.05)), r6(rng.uniform(-0.05, 0.05)),
                                     r6(sum(heights[i] for i in idx) / len(idx))],
                          "order": ">".join(members), "offset": r6(rng.uniform(0.05, 0.3))})
    return {"format": "iss-scene/1", "name": name, "strands": strands, "crossings": crossings}


def case_study_base(name):
    """Variant 1 of the case study (studies/scenes/case-study-v1.json), with its strands written out."""
    with open(os.path.join(ROOT, "studies", "scenes", "case-study-v1.json")) as f:
        sc = json.load(f)
    sc["name"] = name
    return sc


def transformed(points, f):
    return [f(p) for p in points]


def map_scene(sc, name, point, scale_E=1.0, twist_sign=1.0):
    """The scene with every point through `point` (supports, handles), lengths scaled by the same
    factor as `point` scales, E by scale_E, twists times twist_sign."""
    t = json.loads(json.dumps(sc))
    t["name"] = name
    factor = abs(point([1.0, 0.0, 0.0])[2] - point([1.0, 0.0, 1.0])[2])  # the length scale of `point`
    for key in ("defaults",):
        if key in t:
            d = t[key]
            if "material" in d:
                scale_material(d["material"], factor, scale_E)
            if "offset" in d:
                d["offset"] = d["offset"] * factor
            for tk in ("twist_start_deg", "twist_end_deg"):
                if tk in d:
                    d[tk] = twist_sign * d[tk] + 0.0
    for s in t["strands"]:
        s["start"], s["end"] = point(s["start"]), point(s["end"])
        s["length"] = s["length"] * factor
        if "material" in s:
            scale_material(s["material"], factor, scale_E)
        for tk in ("twist_start_deg", "twist_end_deg"):
            if tk in s:
                s[tk] = twist_sign * s[tk] + 0.0  # + 0.0: no -0.0 in the files
    for c in t.get("crossings", []):
        c["handle"] = point(c["handle"])
        if "offset" in c:
            c["offset"] = c["offset"] * factor
    return t


def scale_material(m, factor, scale_E):
    for k in ("width", "thickness"):
        if k in m:
            m[k] = m[k] * factor
    if "E" in m:
        m["E"] = m["E"] * scale_E


BUILT_IN_MATERIAL = {"E": 8.0e9, "nu": 0.3, "width": 0.150, "thickness": 0.006, "torsion": "thin-strip"}
BUILT_IN_OFFSET = 0.2  # include/iss/section.hpp, include/iss/scene.hpp


def explicit(sc):
    """The same scene with every material and offset written on its strand or crossing."""
    t = json.loads(json.dumps(sc))
    d = t.get("defaults", {})
    for st in t["strands"]:
        st["material"] = dict(BUILT_IN_MATERIAL, **d.get("material", {}), **st.get("material", {}))
    for cr in t.get("crossings", []):
        cr.setdefault("offset", d.get("offset", BUILT_IN_OFFSET))
    d.pop("material", None)
    d.pop("offset", None)
    return t


def twins(rng, sc, name):
    """[(kind, scene, manifest entry)] for base scene sc."""
    out = []
    phi = rng.uniform(0, 360)
    tx, ty = rng.uniform(-50, 50), rng.uniform(-50, 50)
    c, s = math.cos(math.radians(phi)), math.sin(math.radians(phi))
    out.append(("rotate", map_scene(sc, name + "-rotate", lambda p: [c * p[0] - s * p[1] + tx, s * p[0] + c * p[1] + ty, p[2]]),
                {"rotation_deg": phi, "translation": [tx, ty, 0.0]}))
    u = explicit(sc)  # built-in values are in metres and Pa: written out, they scale with the rest
    out.append(("units", map_scene(u, name + "-units", lambda p: [1000.0 * x for x in p], scale_E=1e-6),
                {"length_scale": 1000.0, "energy_scale": 1000.0}))
    if len(sc["strands"]) >= 2:
        t = json.loads(json.dumps(sc))
        t["name"] = name + "-permute"
        order = list(range(len(t["strands"])))
        while order == sorted(order):
            rng.shuffle(order)
        t["strands"] = [t["strands"][i] for i in order]
        out.append(("permute", t, {"order": [sc["strands"][i]["id"] for i in order]}))
    tops = set()
    for cr in sc.get("crossings", []):
        tops.update(cr["order"].split(">")[:-1])
    candidates = [st["id"] for st in sc["strands"] if st["id"] not in tops]
    rid = rng.choice(candidates)
    t = json.loads(json.dumps(sc))
    t["name"] = name + "-reverse"
    st = next(x for x in t["strands"] if x["id"] == rid)
    dflt = sc.get("defaults", {})
    ts0, te0 = st.get("twist_start_deg", dflt.get("twist_start_deg", 0.0)), st.get("twist_end_deg", dflt.get("twist_end_deg", 0.0))
    st["start"], st["end"] = st["end"], st["start"]
    st["twist_start_deg"], st["twist_end_deg"] = -te0 + 0.0, -ts0 + 0.0
    exact = ((te0 - ts0) % 180.0) == 0.0
    out.append(("reverse", t, {"strand": rid, "exact": exact}))
    out.append(("mirror", map_scene(sc, name + "-mirror", lambda p: [-p[0], p[1], p[2]], twist_sign=-1.0),
                {"mirror": "x"}))
    return out


def study(name, description, scenes, solvers):
    return {"format": "iss-study/1", "name": name, "description": description, "scenes": scenes,
            "solvers": solvers, "tolerances": [1e-10], "overlaps": ["vector"], "repeats": 1, "stages": "interlaced"}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=18)
    ap.add_argument("--bases", type=int, default=900, help="base scenes (each with 4 or 5 twins)")
    ap.add_argument("--peer-bases", type=int, default=2, help="bases (with their twins) the peers run")
    ap.add_argument("--out", default=os.path.join(ROOT, "studies", "stress", "metamorphic"))
    a = ap.parse_args()
    rng = random.Random(a.seed)
    os.makedirs(os.path.join(a.out, "scenes"), exist_ok=True)
    manifest = {"format": "iss-metamorphic-manifest/1", "seed": a.seed, "bases": a.bases,
                "command": "python3 scripts/make-metamorphic-scenes.py --seed %d --bases %d --peer-bases %d"
                           % (a.seed, a.bases, a.peer_bases),
                "twins": []}
    files, peer_files = [], []
    for b in range(a.bases):
        name = "b%04d" % b
        sc = case_study_base(name) if b == 0 else base_scene(rng, name)
        group = [("base", sc, {})] + twins(rng, sc, name)
        for kind, scene, info in group:
            rel = "scenes/%s.json" % scene["name"]
            write_output_file(os.path.join(a.out, rel), json.dumps(scene, indent=1) + "\n")
            files.append(rel)
            if b < a.peer_bases:
                peer_files.append(rel)
            if kind != "base":
                entry = {"base": name, "twin": scene["name"], "kind": kind, "exact": info.pop("exact", True),
                         "energy_scale": info.get("energy_scale", 1.0), "base_file": "scenes/%s.json" % name,
                         "twin_file": rel}
                entry.update(info)
                manifest["twins"].append(entry)
    write_output_file(os.path.join(a.out, "manifest.json"), json.dumps(manifest, indent=1) + "\n")
    write_output_file(os.path.join(a.out, "metamorphic.json"), json.dumps(study(
        "stress-metamorphic", "Generated by %s: %d base scenes and their twins, newton and ipopt-exact."
        % (manifest["command"], a.bases), files, EXACT_PAIR), indent=1) + "\n")
    write_output_file(os.path.join(a.out, "metamorphic-peers.json"), json.dumps(study(
        "stress-metamorphic-peers", "Generated by %s: the first %d base scenes and their twins, the other back-ends "
        "with %d iterations and %g s per stage." % (manifest["command"], a.peer_bases, PEER_BUDGET["max_iter"],
                                                     PEER_BUDGET["time_limit_s"]),
        peer_files, [{"name": p, "options": dict(PEER_BUDGET)} for p in PEERS]), indent=1) + "\n")
    print("make-metamorphic-scenes.py: %d scenes (%d bases, %d twins) in %s; peers on %d scenes"
          % (len(files), a.bases, len(manifest["twins"]), a.out, len(peer_files)))


if __name__ == "__main__":
    try:
        main()
    except OutputFileError as e:
        print("make-metamorphic-scenes.py: %s" % e, file=sys.stderr)
        sys.exit(e.exit_code)
