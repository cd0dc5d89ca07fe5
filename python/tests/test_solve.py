"""Solves from Python: the CLI's numbers bit for bit, result files, the check, warm starts, threads."""
import json
import subprocess
import threading

import numpy as np
import pytest

import iss
from conftest import scene_path


def test_solvers_lists_newton():
    names = {s.name: s for s in iss.solvers()}
    assert names["newton"].available and names["newton"].needs_hessian
    assert all(s.description for s in names.values())


def test_stages_and_shapes(case_study, case_study_result):
    r = case_study_result
    assert [s.name for s in r.stages] == list(iss.STAGES)
    assert r.converged and all(s.status == "converged" for s in r.stages)
    for st in r.stages:
        assert st.energy == pytest.approx(st.bending_energy + st.twisting_energy, rel=1e-15)
        assert st.max_violation <= 1e-9
        assert st.iterations >= 0 and st.wall_time_s >= 0
        assert len(st.history["energy"]) == len(st.history["iteration"])
        assert [s.id for s in st.strands] == [s.id for s in case_study.strands]
        for shape, spec in zip(st.strands, case_study.strands):
            n = spec.edges
            assert shape.vertices.shape == (n + 1, 3) and shape.vertices.dtype == np.float64
            assert shape.directors.shape == (n, 3)
            # The supports are clamped: the first and last vertices are the scene's.
            np.testing.assert_array_equal(shape.vertices[0], spec.start)
            np.testing.assert_array_equal(shape.vertices[-1], spec.end)
            np.testing.assert_allclose(np.linalg.norm(shape.directors, axis=1), 1.0, rtol=1e-12)


def test_energies_equal_the_clis_bit_for_bit(iss_binary, case_study_result, tmp_path):
    out = tmp_path / "cli.json"
    subprocess.run([iss_binary, "solve", str(scene_path("case-study-v1")), "--out", str(out)], check=True,
                   stdout=subprocess.DEVNULL)
    cli = json.loads(out.read_text())
    for st, cst in zip(case_study_result.stages, cli["stages"], strict=True):
        assert st.name == cst["stage"]
        assert st.energy == cst["energy"]["total"]
        assert st.bending_energy == cst["energy"]["bending"]
        assert st.iterations == cst["iterations"]
        for shape, cs in zip(st.strands, cst["strands"], strict=True):
            np.testing.assert_array_equal(shape.vertices, np.array(cs["vertices"]))
            np.testing.assert_array_equal(shape.directors, np.array(cs["directors"]))
    # And the file Python writes is the CLI's, but for the measured times.
    py = tmp_path / "py.json"
    case_study_result.save(py)
    strip = lambda d: json.dumps(_without_times(d), sort_keys=True)
    assert strip(json.loads(py.read_text())) == strip(cli)


def _without_times(d):
    if isinstance(d, dict):
        return {k: _without_times(v) for k, v in d.items() if k not in ("wall_time_s", "time_s", "solver_message")}
    if isinstance(d, list):
        return [_without_times(v) for v in d]
    return d


def test_result_file_round_trip(case_study, case_study_result, tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    case_study_result.save(a)
    loaded = iss.Result.load(a, scene=case_study)
    loaded.save(b)
    assert a.read_bytes() == b.read_bytes()
    for s, t in zip(case_study_result.stages, loaded.stages, strict=True):
        assert (s.name, s.status, s.energy, s.iterations, s.wall_time_s) == (t.name, t.status, t.energy, t.iterations,
                                                                              t.wall_time_s)
        np.testing.assert_array_equal(s.history["energy"], t.history["energy"])
        for u, v in zip(s.strands, t.strands, strict=True):
            np.testing.assert_array_equal(u.vertices, v.vertices)


def test_bad_result_file_names_file_and_field(tmp_path, case_study_result):
    p = tmp_path / "r.json"
    case_study_result.save(p)
    d = json.loads(p.read_text())
    d["stages"][1]["strands"][0]["vertices"][3] = [0.0, 1.0]
    p.write_text(json.dumps(d))
    with pytest.raises(ValueError, match=r"r\.json: stages\[1\]\.strands\[0\]\.vertices\[3\]"):
        iss.Result.load(p)


def test_save_refuses_a_directory(tmp_path, case_study_result):
    with pytest.raises(OSError):
        case_study_result.save(tmp_path)


def test_check_recomputes_the_verdict(case_study, case_study_result):
    rep = iss.check(case_study, case_study_result)
    assert rep.ok and not rep.mismatches
    assert [s.name for s in rep.stages] == list(iss.STAGES)
    for c, s in zip(rep.stages, case_study_result.stages):
        assert c.converged
        assert c.energy == pytest.approx(s.energy, rel=1e-12)


def test_check_finds_a_moved_vertex(case_study, case_study_result, tmp_path):
    p = tmp_path / "r.json"
    case_study_result.save(p)
    d = json.loads(p.read_text())
    d["stages"][2]["strands"][1]["vertices"][10][2] += 1e-3
    p.write_text(json.dumps(d))
    rep = iss.check(case_study, iss.Result.load(p, scene=case_study))
    assert not rep.ok
    assert any("stages[2]" in m for m in rep.mismatches)


def test_warm_start_from_the_solution(case_study, case_study_result):
    # Started at a converged point, Newton's first step is already below the verdict's tolerances;
    # two iterations allow for one correction of the rounding of the stored shape.
    again = iss.solve(case_study, start=case_study_result)
    for st, ref in zip(again.stages, case_study_result.stages, strict=True):
        assert st.status == "converged"
        assert st.largest_subproblem_iterations <= 2, (st.name, st.largest_subproblem_iterations)
        assert st.energy == pytest.approx(ref.energy, rel=1e-9)


def test_stages_prefix_and_refusals(case_study):
    r = iss.solve(case_study, stages=["elastica"])
    assert [s.name for s in r.stages] == ["elastica"]
    with pytest.raises(ValueError, match="prefix"):
        iss.solve(case_study, stages=["twisted"])
    with pytest.raises(ValueError, match="unknown back-end"):
        iss.solve(case_study, solver="no-such")
    with pytest.raises(ValueError, match="max_iter"):
        iss.solve(case_study, max_iter="many")


def test_threaded_solves_equal_serial_ones():
    names = ["case-study-v1", "case-study-v2", "case-study-order-1-3-2"]
    scenes = [iss.Scene.load(scene_path(n)) for n in names]
    serial = [iss.solve(s) for s in scenes]
    threaded = [None] * len(scenes)

    def run(k):
        threaded[k] = iss.solve(scenes[k])

    threads = [threading.Thread(target=run, args=(k,)) for k in range(len(scenes))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(serial, threaded, strict=True):
        for s, t in zip(a.stages, b.stages, strict=True):
            assert (s.status, s.energy, s.iterations) == (t.status, t.energy, t.iterations)
            for u, v in zip(s.strands, t.strands, strict=True):
                np.testing.assert_array_equal(u.vertices, v.vertices)
                np.testing.assert_array_equal(u.directors, v.directors)
