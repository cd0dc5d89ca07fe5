"""Exports, each read back by an independent reader: pygltflib (GLB), rhino3dm (.3dm), csv, OBJ text."""
import csv
import io
import os
import subprocess
import sys

import numpy as np
import pytest

import iss
from conftest import scene_path


def _rhino3dm():
    """rhino3dm is optional for the package; the test command (ISS_REQUIRE_RHINO=1) requires it."""
    if os.environ.get("ISS_REQUIRE_RHINO") == "1":
        import rhino3dm
        return rhino3dm
    return pytest.importorskip("rhino3dm")


def _widths(scene):
    return {s.id: s.material.width for s in scene.strands}


def test_glb_reads_back(case_study, case_study_result, tmp_path):
    import pygltflib
    p = tmp_path / "r.glb"
    case_study_result.export(p)
    g = pygltflib.GLTF2().load(str(p))
    assert g.asset.version == "2.0"
    blob = g.binary_blob()
    st = case_study_result.stage("interlaced")
    assert [n.name for n in g.nodes] == [f"strand_{s.id}" for s in st.strands]

    def read(accessor_index, width):
        a = g.accessors[accessor_index]
        v = g.bufferViews[a.bufferView]
        dtype = {5126: np.float32, 5125: np.uint32}[a.componentType]
        data = np.frombuffer(blob, dtype=dtype, count=a.count * width, offset=v.byteOffset + (a.byteOffset or 0))
        return data.reshape(a.count, width) if width > 1 else data

    widths = _widths(case_study)
    for mesh, shape in zip(g.meshes, st.strands):
        prim = mesh.primitives[0]
        pos = read(prim.attributes.POSITION, 3)
        n = len(shape.vertices)
        assert pos.shape == (2 * n, 3)
        # The ribbon's two edges straddle the centreline at the strand's true width.
        np.testing.assert_allclose(0.5 * (pos[0::2] + pos[1::2]), shape.vertices, atol=1e-6)
        np.testing.assert_allclose(np.linalg.norm(pos[1::2] - pos[0::2], axis=1), widths[shape.id], rtol=1e-5)
        idx = read(prim.indices, 1)
        assert len(idx) == 3 * 2 * (n - 1) and idx.max() == 2 * n - 1
        curv = read(getattr(prim.attributes, "_CURVATURE"), 1)
        twist = read(getattr(prim.attributes, "_TWIST"), 1)
        forces = case_study_result.internal_forces("interlaced").strand(shape.id)
        np.testing.assert_allclose(curv[2:-2:2], np.hypot(forces.curvature_m1, forces.curvature_m2), rtol=1e-6)
        np.testing.assert_allclose(twist[2:-2:2], forces.twist_rate, rtol=1e-6, atol=1e-9)


def test_3dm_reads_back(case_study, case_study_result, tmp_path):
    rhino3dm = _rhino3dm()
    p = tmp_path / "r.3dm"
    case_study_result.export(p, format="3dm")
    m = rhino3dm.File3dm.Read(str(p))
    assert m.Settings.ModelUnitSystem == rhino3dm.UnitSystem.Meters
    st = case_study_result.stage("interlaced")
    layers = [m.Layers[k].Name for k in range(len(m.Layers))]
    assert layers == [f"strand {s.id}" for s in st.strands]
    by_layer = {}
    for obj in m.Objects:
        by_layer.setdefault(obj.Attributes.LayerIndex, []).append(obj.Geometry)
    for k, shape in enumerate(st.strands):
        geoms = by_layer[k]
        curves = [g for g in geoms if isinstance(g, rhino3dm.PolylineCurve)]
        meshes = [g for g in geoms if isinstance(g, rhino3dm.Mesh)]
        assert len(curves) == 1 and len(meshes) == 1
        pts = np.array([[curves[0].Point(i).X, curves[0].Point(i).Y, curves[0].Point(i).Z]
                        for i in range(curves[0].PointCount)])
        np.testing.assert_allclose(pts, shape.vertices, atol=1e-12)
        mesh = meshes[0]
        assert len(mesh.Vertices) == 2 * len(shape.vertices) and len(mesh.Faces) == len(shape.directors)


def test_csv_reads_back(case_study_result, tmp_path):
    p = tmp_path / "r.csv"
    case_study_result.export(p)
    rows = list(csv.DictReader(io.StringIO(p.read_text())))
    st = case_study_result.stage("interlaced")
    for shape in st.strands:
        mine = [r for r in rows if r["strand"] == shape.id]
        assert len(mine) == len(shape.vertices)
        v = np.array([[float(r["x"]), float(r["y"]), float(r["z"])] for r in mine])
        np.testing.assert_array_equal(v, shape.vertices)  # repr: every bit
        d = np.array([[float(r["m1_x"]), float(r["m1_y"]), float(r["m1_z"])] for r in mine[:-1]])
        np.testing.assert_array_equal(d, shape.directors)
        assert mine[-1]["m1_x"] == ""


def test_obj_matches_the_glb(case_study_result, tmp_path):
    p = tmp_path / "r.obj"
    case_study_result.export(p)
    v = np.array([[float(c) for c in line.split()[1:]] for line in p.read_text().splitlines() if line.startswith("v ")])
    ribbons = iss.export.ribbons(case_study_result)
    np.testing.assert_allclose(v, np.vstack([r.points for r in ribbons]), atol=1e-9)


def test_exports_refuse_a_directory_and_keep_the_old_file(case_study_result, tmp_path):
    with pytest.raises(OSError):
        case_study_result.export(tmp_path, format="obj")
    p = tmp_path / "keep.glb"
    p.write_bytes(b"old")
    with pytest.raises(ValueError):
        case_study_result.export(p, format="stl")
    assert p.read_bytes() == b"old"


def test_cli_export(iss_binary, case_study_result, tmp_path):
    r = tmp_path / "r.json"
    case_study_result.save(r)
    out = tmp_path / "cli.glb"
    env = dict(os.environ, ISS_PYTHON=sys.executable)
    subprocess.run([iss_binary, "export", str(r), "--scene", str(scene_path("case-study-v1")), "--format", "gltf",
                    "--out", str(out)], check=True, env=env, stdout=subprocess.DEVNULL)
    py = tmp_path / "py.glb"
    case_study_result.export(py)
    assert out.read_bytes() == py.read_bytes()
    bad = subprocess.run([iss_binary, "export", str(r), "--scene", str(scene_path("case-study-v1")), "--format",
                          "csv", "--out", str(tmp_path)], env=env, capture_output=True, text=True)
    assert bad.returncode == 2 and "--out" in bad.stderr
    missing = subprocess.run([iss_binary, "export", str(tmp_path / "none.json"), "--scene",
                              str(scene_path("case-study-v1")), "--format", "csv", "--out", str(tmp_path / "x.csv")],
                             env=env, capture_output=True, text=True)
    assert missing.returncode == 2 and "none.json" in missing.stderr
    assert not (tmp_path / "x.csv").exists()
