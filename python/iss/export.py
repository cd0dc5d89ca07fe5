"""Exports of a stage's shape: OBJ, glTF 2.0 binary (.glb), Rhino .3dm, CSV (docs/python.md, "Exports").

One ribbon mesh for every mesh format (``ribbon``): at each centreline vertex x_i the director d_i,
the normalised mean of its edges' m1 (an end vertex: its edge's), and the two points
x_i -+ (b/2) d_i, b the strand's true width; one quad per edge. All in metres. Every file goes
through the project's one writer (whole or not at all, never over a device, FIFO or directory:
docs/output-files.md); the target is checked before anything is computed.

Also a command, which ``iss export`` runs:

    python -m iss.export RESULT --scene SCENE --format obj|gltf|3dm|csv --out PATH [--stage NAME]
"""
from __future__ import annotations

import argparse
import io
import json
import os
import struct
import sys
import tempfile
from dataclasses import dataclass
from typing import Dict, List, Optional

import numpy as np

from . import _iss

FORMATS = ("obj", "gltf", "3dm", "csv")
_EXTENSIONS = {".obj": "obj", ".glb": "gltf", ".gltf": "gltf", ".3dm": "3dm", ".csv": "csv"}


@dataclass(frozen=True)
class Ribbon:
    """One strand's ribbon: 2 (n+1) points (vertex i's are rows 2i and 2i+1) and n quads."""

    id: str
    width: float
    centreline: np.ndarray  # (n+1, 3)
    points: np.ndarray  # (2(n+1), 3)
    normals: np.ndarray  # (2(n+1), 3): the mean of the edges' m2, normalised
    quads: np.ndarray  # (n, 4) indices into points, counter-clockwise seen from +m2
    curvature: np.ndarray  # (2(n+1),) |curvature| at the point's centreline vertex, 1/m
    twist: np.ndarray  # (2(n+1),) twist rate at the point's centreline vertex, rad/m


def _vertex_mean(edge_vectors: np.ndarray) -> np.ndarray:
    """Per vertex, the normalised mean of its (one or two) edges' vectors."""
    v = np.vstack([edge_vectors[:1], 0.5 * (edge_vectors[:-1] + edge_vectors[1:]), edge_vectors[-1:]])
    return v / np.linalg.norm(v, axis=1)[:, None]


def _at_vertices(interior: np.ndarray) -> np.ndarray:
    """Values of interior vertices 1 ... n-1 extended to 0 ... n: an end vertex takes its neighbour's
    (the discrete model defines curvature and twist at interior vertices only)."""
    return np.concatenate([interior[:1], interior, interior[-1:]])


def ribbons(result, stage: Optional[str] = None) -> List[Ribbon]:
    """The ribbons of every strand at the end of ``stage`` (None: the result's last stage)."""
    if result.scene is None:
        raise ValueError("exports need the scene for the strands' widths: Result.load(path, scene=...)")
    index = len(result.stages) - 1 if stage is None else result._stage_index(stage)
    st = result.stages[index]
    moments = _iss.stage_moments(result._native, index)
    out = []
    for shape, m in zip(st.strands, moments):
        width = result.scene.strand(shape.id).material.width
        x, d = shape.vertices, shape.directors
        t = np.diff(x, axis=0)
        t /= np.linalg.norm(t, axis=1)[:, None]
        m1 = d - np.sum(d * t, axis=1)[:, None] * t
        m1 /= np.linalg.norm(m1, axis=1)[:, None]
        m2 = np.cross(t, m1)
        dv, nv = _vertex_mean(m1), _vertex_mean(m2)
        h = 0.5 * width * dv
        points = np.empty((2 * len(x), 3))
        points[0::2] = x - h
        points[1::2] = x + h
        normals = np.repeat(nv, 2, axis=0)
        j = np.arange(len(d))
        # (x_j - h, x_{j+1} - h, x_{j+1} + h, x_j + h): counter-clockwise about t x m1 = m2.
        quads = np.stack([2 * j, 2 * j + 2, 2 * j + 3, 2 * j + 1], axis=1)
        curv = _at_vertices(np.hypot(m["curvature_m1"], m["curvature_m2"]))
        twist = _at_vertices(np.asarray(m["twist_rate"]))
        out.append(Ribbon(shape.id, width, x.copy(), points, normals, quads, np.repeat(curv, 2), np.repeat(twist, 2)))
    return out


# ---- formats -------------------------------------------------------------------------------------
def obj_bytes(result, stage: Optional[str] = None) -> bytes:
    st = result.stages[-1] if stage is None else result.stage(stage)
    lines = [f"# iss ribbon mesh: scene {result.scene.name}, back-end {result.solver}, stage {st.name} ({st.status}), "
             "metres", ""]
    base = 1
    for r in ribbons(result, stage):
        lines.append(f"o strand_{r.id}")
        lines += [f"v {p[0]:.9f} {p[1]:.9f} {p[2]:.9f}" for p in r.points]
        lines += [f"vn {n[0]:.9f} {n[1]:.9f} {n[2]:.9f}" for n in r.normals]
        lines += ["f " + " ".join(f"{base + i}//{base + i}" for i in q) for q in r.quads]
        base += len(r.points)
    return ("\n".join(lines) + "\n").encode()


def csv_bytes(result, stage: Optional[str] = None) -> bytes:
    """One row per vertex: strand, vertex index, x, y, z (m), and the director m1 of the edge that
    starts there (empty on the last vertex)."""
    st = result.stages[-1] if stage is None else result.stage(stage)
    buf = io.StringIO()
    buf.write("strand,vertex,x,y,z,m1_x,m1_y,m1_z\n")
    for s in st.strands:
        for i, p in enumerate(s.vertices):
            d = ",".join(repr(float(c)) for c in s.directors[i]) if i < len(s.directors) else ",,"
            buf.write(f"{s.id},{i},{float(p[0])!r},{float(p[1])!r},{float(p[2])!r},{d}\n")
    return buf.getvalue().encode()


_COLOURS = [(0.84, 0.37, 0.0, 1.0), (0.0, 0.45, 0.70, 1.0), (0.0, 0.62, 0.45, 1.0), (0.80, 0.47, 0.65, 1.0),
            (0.94, 0.89, 0.26, 1.0), (0.34, 0.71, 0.91, 1.0)]


def glb_bytes(result, stage: Optional[str] = None) -> bytes:
    """glTF 2.0, binary: one node and mesh per strand (``strand_<id>``), triangles, with POSITION,
    NORMAL and the per-vertex attributes ``_CURVATURE`` (1/m) and ``_TWIST`` (rad/m), float32."""
    st = result.stages[-1] if stage is None else result.stage(stage)
    blob = bytearray()
    views, accessors, meshes, nodes, materials = [], [], [], [], []

    def add(array: np.ndarray, component: int, kind: str, target: Optional[int], with_bounds: bool) -> int:
        while len(blob) % 4:
            blob.append(0)
        data = np.ascontiguousarray(array)
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": data.nbytes,
                      **({"target": target} if target else {})})
        blob.extend(data.tobytes())
        acc = {"bufferView": len(views) - 1, "componentType": component, "count": int(data.shape[0]), "type": kind}
        if with_bounds:
            acc["min"] = [float(v) for v in data.min(axis=0).reshape(-1)]
            acc["max"] = [float(v) for v in data.max(axis=0).reshape(-1)]
        accessors.append(acc)
        return len(accessors) - 1

    FLOAT, UINT = 5126, 5125
    ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
    for k, r in enumerate(ribbons(result, stage)):
        tris = np.concatenate([r.quads[:, [0, 1, 2]], r.quads[:, [0, 2, 3]]]).astype(np.uint32).reshape(-1)
        attributes = {
            "POSITION": add(r.points.astype(np.float32), FLOAT, "VEC3", ARRAY_BUFFER, True),
            "NORMAL": add(r.normals.astype(np.float32), FLOAT, "VEC3", ARRAY_BUFFER, False),
            "_CURVATURE": add(r.curvature.astype(np.float32), FLOAT, "SCALAR", ARRAY_BUFFER, True),
            "_TWIST": add(r.twist.astype(np.float32), FLOAT, "SCALAR", ARRAY_BUFFER, True),
        }
        indices = add(tris, UINT, "SCALAR", ELEMENT_ARRAY_BUFFER, False)
        materials.append({"name": f"strand_{r.id}", "doubleSided": True,
                          "pbrMetallicRoughness": {"baseColorFactor": list(_COLOURS[k % len(_COLOURS)]),
                                                   "metallicFactor": 0.0, "roughnessFactor": 0.8}})
        meshes.append({"name": f"strand_{r.id}", "primitives": [{"attributes": attributes, "indices": indices,
                                                                  "material": k, "mode": 4}]})
        nodes.append({"name": f"strand_{r.id}", "mesh": k, "extras": {"width_m": r.width}})
    while len(blob) % 4:
        blob.append(0)
    doc = {
        "asset": {"version": "2.0", "generator": "iss (python/iss/export.py)"},
        "scene": 0,
        "scenes": [{"name": result.scene.name, "nodes": list(range(len(nodes))),
                    "extras": {"stage": st.name, "status": st.status, "solver": result.solver, "units": "m"}}],
        "nodes": nodes, "meshes": meshes, "materials": materials, "accessors": accessors, "bufferViews": views,
        "buffers": [{"byteLength": len(blob)}],
    }
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    total = 12 + 8 + len(js) + 8 + len(blob)
    return (struct.pack("<III", 0x46546C67, 2, total) + struct.pack("<II", len(js), 0x4E4F534A) + js +
            struct.pack("<II", len(blob), 0x004E4942) + bytes(blob))


def rhino_bytes(result, stage: Optional[str] = None) -> bytes:
    """Rhino 8 .3dm (rhino3dm): model units metres; one layer per strand (``strand <id>``) holding the
    centreline polyline and the ribbon mesh."""
    try:
        import rhino3dm
    except ImportError as e:
        raise RuntimeError("format 3dm needs rhino3dm (pip install rhino3dm==8.35.0, or the package's "
                           "[rhino] extra)") from e
    model = rhino3dm.File3dm()
    model.Settings.ModelUnitSystem = rhino3dm.UnitSystem.Meters
    for k, r in enumerate(ribbons(result, stage)):
        layer = rhino3dm.Layer()
        layer.Name = f"strand {r.id}"
        c = _COLOURS[k % len(_COLOURS)]
        layer.Color = tuple(int(round(255 * v)) for v in c)
        index = model.Layers.Add(layer)
        attrs = rhino3dm.ObjectAttributes()
        attrs.LayerIndex = index
        attrs.Name = f"strand {r.id} centreline"
        model.Objects.AddCurve(rhino3dm.PolylineCurve([rhino3dm.Point3d(*map(float, p)) for p in r.centreline]), attrs)
        mesh = rhino3dm.Mesh()
        for p in r.points:
            mesh.Vertices.Add(float(p[0]), float(p[1]), float(p[2]))
        for q in r.quads:
            mesh.Faces.AddFace(*(int(i) for i in q))
        for n in r.normals:
            mesh.Normals.Add(float(n[0]), float(n[1]), float(n[2]))
        mattrs = rhino3dm.ObjectAttributes()
        mattrs.LayerIndex = index
        mattrs.Name = f"strand {r.id} ribbon"
        model.Objects.AddMesh(mesh, mattrs)
    # rhino3dm writes only to a path: to a private temporary folder, then through the project's writer.
    with tempfile.TemporaryDirectory(prefix="iss-3dm-") as tmp:
        path = os.path.join(tmp, "model.3dm")
        if not model.Write(path, 8):
            raise RuntimeError("rhino3dm could not write the model")
        with open(path, "rb") as f:
            return f.read()


_WRITERS = {"obj": obj_bytes, "gltf": glb_bytes, "3dm": rhino_bytes, "csv": csv_bytes}


def format_of(path: str, format: Optional[str]) -> str:
    if format is None:
        ext = os.path.splitext(path)[1].lower()
        if ext not in _EXTENSIONS:
            raise ValueError(f"{path}: cannot tell the format from the extension; give format= one of {', '.join(FORMATS)}")
        return _EXTENSIONS[ext]
    if format not in _WRITERS:
        raise ValueError(f"format: {format!r} is not one of {', '.join(FORMATS)}")
    return format


def export(result, path, format: Optional[str] = None, stage: Optional[str] = None) -> None:
    """Writes ``result``'s stage (None: its last) to ``path`` as ``format`` (obj, gltf, 3dm, csv)."""
    path = os.fspath(path)
    fmt = format_of(path, format)
    _iss.check_output_target(path)  # a bad target costs no work
    _iss.write_output_file(path, _WRITERS[fmt](result, stage))


def main(argv: Optional[List[str]] = None) -> int:
    """``iss export``: exit 0 written, 2 bad input (including a refused target), 3 a failed write."""
    from ._errors import SceneError
    from ._result import Result
    from ._scene import Scene

    ap = argparse.ArgumentParser(prog="iss export", description="Export a result's shape as OBJ, glTF (GLB), Rhino "
                                 ".3dm or CSV: ribbons at the strands' true widths, in metres.")
    ap.add_argument("result", metavar="RESULT", help="iss-result/1 file")
    ap.add_argument("--scene", required=True, help="the iss-scene/1 file it was solved from (for the widths)")
    ap.add_argument("--format", required=True, choices=FORMATS)
    ap.add_argument("--out", required=True, help="output file")
    ap.add_argument("--stage", default=None, choices=["elastica", "twisted", "interlaced"],
                    help="the stage to export (default: the result's last)")
    a = ap.parse_args(argv)
    try:
        _iss.check_output_target(a.out)
    except OSError as e:
        print(f"iss export: --out: {e}", file=sys.stderr)
        return 2
    try:
        scene = Scene.load(a.scene)
        result = Result.load(a.result, scene=scene)
        data = _WRITERS[a.format](result, a.stage)
    except (SceneError, ValueError, KeyError, RuntimeError) as e:
        print(f"iss export: {e}", file=sys.stderr)
        return 2
    try:
        _iss.write_output_file(a.out, data)
    except OSError as e:
        print(f"iss export: {e}", file=sys.stderr)
        return 3
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
