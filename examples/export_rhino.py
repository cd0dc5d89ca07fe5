"""Solve a weave and export it to Rhino (.3dm: a layer per strand, centreline and ribbon mesh, metres),
and to glTF for the web.

    .venv/bin/python examples/export_rhino.py --out weave.3dm [--scene SCENE]
"""
import argparse
import pathlib

import iss

ROOT = pathlib.Path(__file__).resolve().parents[1]

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--scene", default=str(ROOT / "studies/scenes/case-study-order-1-3-2.json"))
ap.add_argument("--out", required=True, help="the .3dm file; a .glb is written beside it")
a = ap.parse_args()

scene = iss.Scene.load(a.scene)
result = iss.solve(scene)
print(result)
result.export(a.out, format="3dm")
glb = str(pathlib.Path(a.out).with_suffix(".glb"))
result.export(glb, format="gltf")
print(f"wrote {a.out} and {glb}")
