"""Sweep the case study's handle along a line and plot the stage III energy and the smallest
eigenvalue of the reduced Hessian (stability) against its position.

    .venv/bin/python examples/handle_sweep.py --out sweep.png [--steps 11] [--from -0.4] [--to 0.6]

Without --out it prints the table only (matplotlib is then not needed).

Each solve warm-starts from the one before (`start=`): stages I and II do not depend on the handle,
and stage III starts from the neighbouring shape. The handle enters the model only through the
choice of the strands' vertices nearest to it on the stage II shapes (docs/model.md, stage III), so
energy and stability are piecewise constant along the sweep, and jump where a nearest vertex
changes (a warm start on an unchanged choice takes no iteration).
"""
import argparse
import io
import pathlib

import numpy as np

import iss

ROOT = pathlib.Path(__file__).resolve().parents[1]

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--scene", default=str(ROOT / "studies/scenes/case-study-v1.json"))
ap.add_argument("--steps", type=int, default=11)
ap.add_argument("--from", dest="x0", type=float, default=-0.4, help="handle x at the start of the sweep, m")
ap.add_argument("--to", dest="x1", type=float, default=0.6, help="handle x at its end, m")
ap.add_argument("--out", help="the figure (PNG; needs matplotlib)")
a = ap.parse_args()

base = iss.Scene.load(a.scene)
xs = np.linspace(a.x0, a.x1, a.steps)
energies, smallest, previous = [], [], None
for x in xs:
    scene = base.copy()
    h = scene.crossings[0].handle
    scene.crossings[0].handle = (float(x), h[1], h[2])
    r = iss.solve(scene, start=previous)
    st = r.stage("interlaced")
    energies.append(st.energy if st.converged else np.nan)
    smallest.append(r.stability("interlaced", k=1)[0] if st.converged else np.nan)
    print(f"handle x = {x:+.3f} m: {st.status}, E = {st.energy:.6f} J, smallest eigenvalue {smallest[-1]:.3e}, "
          f"{st.iterations} iterations")
    previous = r
if not a.out:
    raise SystemExit(0)

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(6, 5))
ax1.plot(xs, energies, "o-")
ax1.set_ylabel("stage III energy (J)")
ax2.semilogy(xs, smallest, "s-", color="C1")
ax2.set_ylabel("smallest eigenvalue\n(reduced Hessian, unit-free)")
ax2.set_xlabel("handle x (m)")
fig.suptitle(f"{base.name}: handle swept along x")
fig.tight_layout()
buf = io.BytesIO()
fig.savefig(buf, format="png", dpi=120)
iss._iss.write_output_file(a.out, buf.getvalue())  # the project's writer: whole or not at all
print(f"wrote {a.out}")
