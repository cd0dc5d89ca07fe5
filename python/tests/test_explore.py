"""The explorer's model side (iss.explore, docs/explorer.md), without a browser: the drawn fields are
the model's (they integrate to the stage's energies), the ribbons have the strands' true width, and
a session re-solves only what a change touches and never lets an unconverged shape replace the last
converged one. The page itself is tested in a browser by scripts/test-explorer.sh."""
import os

import numpy as np
import pytest

import iss
from iss.explore import Session, ribbon_mesh, status_markdown, vertex_fields

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
SCENE = os.path.join(ROOT, "studies", "scenes", "case-study-v1.json")


@pytest.fixture(scope="module")
def result():
    return iss.solve(iss.Scene.load(SCENE))


def test_the_fields_integrate_to_the_stage_energies(result):
    for stage in result.stages:
        for st in stage.strands:
            f = vertex_fields(st.vertices, st.directors, st.stiffness, st.rest_edge_length)
            lv = 2 * st.rest_edge_length  # the Voronoi length of an interior vertex
            bending = float(np.sum(f["bending energy density"][1:-1]) * lv)
            twist = f["twist rate"][1:-1] * st.rest_edge_length
            twisting = float(np.sum(st.stiffness[2] * twist ** 2 / lv))
            assert bending == pytest.approx(st.bending_energy, rel=1e-12, abs=1e-12)
            assert twisting == pytest.approx(st.twisting_energy, rel=1e-9, abs=1e-9)
            assert np.all(f["curvature"] >= 0)


def test_the_ribbons_have_the_strands_width(result):
    scene = iss.Scene.load(SCENE)
    for st in result.stages[-1].strands:
        width = scene.strand(st.id).material.width
        pts, faces = ribbon_mesh(st.vertices, st.directors, width)
        assert pts.shape == (2 * len(st.vertices), 3)
        assert faces.shape == (2 * (len(st.vertices) - 1), 3)
        np.testing.assert_allclose(np.linalg.norm(pts[1::2] - pts[0::2], axis=1), width, rtol=1e-12)
        np.testing.assert_allclose(0.5 * (pts[1::2] + pts[0::2]), st.vertices, atol=1e-15)


def test_a_handle_move_re_solves_stage_three_only():
    s = Session(iss.Scene.load(SCENE))
    first = s.solve(s.scene.copy(), "newton")
    assert first.converged and s.good is first
    moved = s.scene.copy()
    moved.crossings[0].handle = (0.45, 0.26, 2.0)  # variant 2's handle: other vertices
    second = s.solve(moved, "newton")
    assert second.converged
    assert [st.reused_from for st in second.result.stages] == ["shape 1", "shape 1", ""]
    assert second.result.stages[-1].iterations > 0
    assert second.result.stages[-1].energy != first.result.stages[-1].energy
    assert second.smallest_eigenvalue > 0  # a stable shape
    twisted = moved.copy()
    twisted.strands[1].twist_end_deg = 40.0
    third = s.solve(twisted, "newton")
    assert third.result.stages[0].reused_from == "shape 1"  # stage I does not see twists
    assert third.result.stages[1].reused_from == ""
    assert third.result.stages[1].reused_subproblems == 2  # the two strands whose twist did not change
    assert "converged" in status_markdown(third, s.good)


def test_an_unconverged_shape_never_replaces_the_last_converged_one():
    s = Session(iss.Scene.load(SCENE))
    good = s.solve(s.scene.copy(), "newton")
    moved = s.scene.copy()
    moved.crossings[0].handle = (0.45, 0.26, 2.0)
    bad = s.solve(moved, "newton", max_iter=2)  # newton needs one or two dozen iterations here
    assert not bad.converged
    assert s.good is good and s.last is bad
    text = status_markdown(bad, s.good)
    assert "NOT CONVERGED" in text and f"shape {good.number}" in text
