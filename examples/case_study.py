"""Solve the paper's case study (variant 1) from Python and print what `iss solve` prints.

    .venv/bin/python examples/case_study.py [SCENE] [--solver newton] [--out result.json]
"""
import argparse
import pathlib

import iss

ROOT = pathlib.Path(__file__).resolve().parents[1]

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("scene", nargs="?", default=str(ROOT / "studies/scenes/case-study-v1.json"))
ap.add_argument("--solver", default="newton")
ap.add_argument("--out", help="write the iss-result/1 file here")
a = ap.parse_args()

scene = iss.Scene.load(a.scene)
result = iss.solve(scene, solver=a.solver)
print(f"{scene.name} with {result.solver}:")
for st in result.stages:
    print(f"  {st.name:<10} {st.status:<14} iter {st.iterations:4d}  E {st.energy:.10g} J  viol {st.max_violation:.2e}  "
          f"stat {st.stationarity:.2e}  {st.wall_time_s:.3f} s")
forces = result.internal_forces("interlaced")
for s in forces.strands:
    print(f"  strand {s.id}: |M1| <= {abs(s.moment_m1).max():.1f} N m, |M2| <= {abs(s.moment_m2).max():.1f} N m, "
          f"|T| <= {abs(s.twisting_moment).max():.2f} N m, axial {min(s.axial_force[1:-1]):.1f} .. "
          f"{max(s.axial_force[1:-1]):.1f} N")
print(f"  smallest reduced-Hessian eigenvalues (interlaced): {result.stability('interlaced', k=3)}")
if a.out:
    result.save(a.out)
    print(f"  wrote {a.out}")
