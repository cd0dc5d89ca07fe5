#!/usr/bin/env python3
"""Writes the stress scenes (iss-scene/1) into studies/stress/scenes/ and the two stress studies
(iss-study/1): studies/stress.json (newton and ipopt-exact on every scene),
studies/stress/budgeted.json (the other back-ends with small budgets on a subset),
studies/stress/large.json (1000 and 2000 edges) and studies/stress/perturbed.json (perturbed
starting points on six scenes).

Deterministic, Python 3 standard library only: run it again and `git diff` stays empty.

Unit scaling rule (checked by tests/test_invariants.cpp): scale every length by s (s = 1000 for
metres -> millimetres). The bending and twisting stiffnesses are E*t*b^3/12 etc., so they scale as
E*s^4, and a discrete energy sum B*kappa^2/lbar scales as E*s^4 * s^-2 * s^-1 = E*s^3. For the
millimetre energies to come out in N*mm = 1e3 J, E_mm * s^3 = 1e3 * E_Pa, i.e. E_mm = E_Pa * 1e-6:
E in N/mm^2 = MPa. Then energy_mm = 1e3 * energy_m exactly in
exact arithmetic (floating-point rounding of the decimal inputs aside). Angles and nu do not scale.

Perturbed starting points are not expressible in a scene (every stage starts from the flat strand or
the previous stage's result); they are a study option instead ("perturbations" x "seeds",
docs/studies.md), swept by studies/stress/perturbed.json.
"""
import json
import math
import os
import sys

from output_file import OutputFileError, write_output_file

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "studies", "stress", "scenes")

E = 8.0e9
NU = 0.3
WIDTH = 0.150
LARGE = ["stress/scenes/edges-1000.json", "stress/scenes/edges-2000.json"]
THICK = 0.006


def material(E=E, width=WIDTH, thickness=THICK):
    return {"E": E, "nu": NU, "width": width, "thickness": thickness, "torsion": "thin-strip"}


def single(name, l_init, ratio, edges=21, twist_end=0.0, mat=None, unit=1.0):
    span = l_init * ratio
    return {
        "format": "iss-scene/1",
        "name": name,
        "defaults": {"material": mat or material(), "edges": edges, "twist_start_deg": 0.0,
                     "twist_end_deg": twist_end},
        "strands": [{"id": "a", "start": [-0.5 * span, 0.0, 0.0], "end": [0.5 * span, 0.0, 0.0],
                     "length": l_init}],
        "crossings": [],
    }


def case_study(scale, E_value, name):
    """The case study's variant 1 (studies/scenes/case-study-v1.json), every length times `scale`."""
    s = scale
    rows = [("1", 6.0, 3.9, 0.0), ("2", 5.5, 4.0, 60.0), ("3", 7.5, 5.1, 120.0)]
    strands = []
    for sid, l_init, l_tar, deg in rows:
        c = (math.cos(math.radians(deg)), math.sin(math.radians(deg)))
        half = 0.5 * l_tar * s
        strands.append({"id": sid, "start": [-half * c[0], -half * c[1], 0.0],
                        "end": [half * c[0], half * c[1], 0.0], "length": l_init * s})
    return {
        "format": "iss-scene/1",
        "name": name,
        "defaults": {"material": {"E": E_value, "nu": NU, "width": WIDTH * s, "thickness": THICK * s,
                                  "torsion": "thin-strip"},
                     "edges": 21, "twist_start_deg": 0.0, "twist_end_deg": 45.0, "offset": 0.2 * s},
        "strands": strands,
        "crossings": [{"handle": [0.10 * s, 0.05 * s, 2.00 * s], "order": "1>2>3"}],
    }


def write_json(path, value):
    write_output_file(path, json.dumps(value, indent=1) + "\n")


def tag(x):
    return ("%g" % x).replace("-", "m").replace(".", "p")


def main():
    os.makedirs(OUT, exist_ok=True)
    scenes = {}
    # Compression l_tar / l_init, one strand of 6 m (the case study's strand 1 has 0.65).
    for r in [0.05, 0.1, 0.2, 0.35, 0.5, 0.65, 0.8, 0.9, 0.95, 0.98, 0.99, 0.995]:
        scenes["compression-%s" % tag(r)] = single("stress-compression-%s" % tag(r), 6.0, r)
    # End twist; note a physical end director cannot tell 0 from 360 degrees.
    for d in [-360, -270, -180, -135, -90, -45, 0, 45, 90, 135, 180, 270, 360]:
        scenes["twist-%s" % tag(d)] = single("stress-twist-%s" % tag(d), 6.0, 0.65, twist_end=float(d))
    # Edge counts, with the case study's 45 degrees of twist.
    for n in [4, 5, 8, 21, 50, 100, 200, 500, 1000, 2000]:
        scenes["edges-%d" % n] = single("stress-edges-%d" % n, 6.0, 0.65, edges=n, twist_end=45.0)
    # Thickness / width (width fixed at 150 mm), with 45 degrees of twist.
    for q in [0.005, 0.01, 0.04, 0.1, 0.25, 0.5, 1.0]:
        scenes["aspect-%s" % tag(q)] = single("stress-aspect-%s" % tag(q), 6.0, 0.65, twist_end=45.0,
                                              mat=material(thickness=WIDTH * q))
    # Unit scaling: the case study in metres (Pa) and in millimetres (MPa).
    scenes["units-m"] = case_study(1.0, E, "stress-units-m")
    scenes["units-mm"] = case_study(1000.0, E * 1e-6, "stress-units-mm")
    for key, sc in scenes.items():
        write_json(os.path.join(OUT, key + ".json"), sc)

    order_scenes = ["scenes/case-study-v1.json"] + [
        "scenes/case-study-order-%s.json" % o for o in ["1-3-2", "2-1-3", "2-3-1", "3-1-2", "3-2-1"]]
    stress_scenes = ["stress/scenes/%s.json" % k for k in scenes]
    accurate = [
        {"name": "newton", "options": {"max_iter": 200, "time_limit_s": 20}},
        {"name": "ipopt-exact", "options": {"max_iter": 500, "time_limit_s": 20}},
    ]
    study = {
        "format": "iss-study/1",
        "name": "stress",
        "description": "Generated by scripts/make-stress-scenes.py: compression, end twist, edges, "
                       "thickness/width, unit scaling and the six case-study orders, with the two "
                       "exact-Hessian back-ends.",
        "scenes": [x for x in stress_scenes if x not in LARGE] + order_scenes,
        "solvers": accurate,
        "tolerances": [1e-10],
        "overlaps": ["vector"],
        "repeats": 1,
        "stages": "interlaced",
    }
    write_json(os.path.join(ROOT, "studies", "stress.json"), study)

    # The large strands in a study of their own: their verdict (least-squares multipliers) alone
    # takes minutes at 2000 edges, so they have tighter budgets and stop after stage II.
    large = {
        "format": "iss-study/1",
        "name": "stress-large",
        "description": "Generated by scripts/make-stress-scenes.py: 1000 and 2000 edges, exact-Hessian "
                       "back-ends with 100 iterations and 10 s per stage, stages I and II (one strand, "
                       "no crossings: stage III would only carry stage II over).",
        "scenes": ["scenes/%s.json" % k[len("stress/scenes/"):-len(".json")] for k in LARGE],
        "solvers": [{"name": "newton", "options": {"max_iter": 100, "time_limit_s": 10}},
                    {"name": "ipopt-exact", "options": {"max_iter": 100, "time_limit_s": 10}}],
        "tolerances": [1e-10],
        "overlaps": ["vector"],
        "repeats": 1,
        "stages": "twisted",
    }
    write_json(os.path.join(ROOT, "studies", "stress", "large.json"), large)

    subset = ["compression-0p05", "compression-0p65", "compression-0p995", "twist-m360", "twist-180",
              "twist-360", "edges-4", "edges-200", "aspect-0p005", "aspect-1", "units-m", "units-mm"]
    budget = {"max_iter": 200, "time_limit_s": 5}
    budgeted = {
        "format": "iss-study/1",
        "name": "stress-budgeted",
        "description": "Generated by scripts/make-stress-scenes.py: the cheaper back-ends with small "
                       "budgets (200 iterations, 5 s per stage) on a subset of the stress scenes.",
        "scenes": ["scenes/%s.json" % k for k in subset] + ["../scenes/case-study-v1.json"],
        "solvers": [{"name": n, "options": dict(budget)} for n in
                    ["ipopt-lbfgs", "nlopt-slsqp", "nlopt-auglag", "ceres-al", "gsl-al"]],
        "tolerances": [1e-10],
        "overlaps": ["vector"],
        "repeats": 1,
        "stages": "interlaced",
    }
    write_json(os.path.join(ROOT, "studies", "stress", "budgeted.json"), budgeted)

    # Perturbed starting points: every stage's start moved by up to a x e-bar per vertex coordinate
    # and a radians per interior angle (clamps kept), five seeds per nonzero amplitude.
    perturbed = {
        "format": "iss-study/1",
        "name": "stress-perturbed",
        "description": "Generated by scripts/make-stress-scenes.py: perturbed starting points (interior "
                       "vertices by up to a rest edge lengths, interior angles by up to a radians, clamps "
                       "kept) on six scenes, amplitudes 0, 0.02, 0.1, 0.3 x seeds 1-5, exact-Hessian "
                       "back-ends with 200 iterations and 10 s per stage.",
        "scenes": ["../scenes/case-study-v1.json", "../scenes/case-study-v2.json",
                   "../scenes/case-study-order-2-1-3.json", "scenes/compression-0p35.json",
                   "scenes/twist-180.json", "scenes/aspect-0p1.json"],
        "solvers": [{"name": n, "options": {"max_iter": 200, "time_limit_s": 10}}
                    for n in ["newton", "ipopt-exact"]],
        "tolerances": [1e-10],
        "overlaps": ["vector"],
        "perturbations": [0, 0.02, 0.1, 0.3],
        "seeds": [1, 2, 3, 4, 5],
        "repeats": 1,
        "stages": "interlaced",
    }
    write_json(os.path.join(ROOT, "studies", "stress", "perturbed.json"), perturbed)


if __name__ == "__main__":
    try:
        main()
    except OutputFileError as e:
        print("make-stress-scenes.py: %s" % e, file=sys.stderr)
        sys.exit(e.exit_code)
