"""Second order and internal forces: stability eigenvalues, moments and axial forces."""
import re
import subprocess

import numpy as np
import pytest

import iss
from conftest import scene_path

CASE_STUDY = ["case-study-v1", "case-study-v2", "case-study-order-1-3-2"]


@pytest.mark.parametrize("name", CASE_STUDY)
def test_stability_positive_at_the_case_studys_shapes(name):
    scene = iss.Scene.load(scene_path(name))
    r = iss.solve(scene)
    assert r.converged
    for stage in iss.STAGES:
        ev = r.stability(stage, k=6)
        assert len(ev) == 6
        assert np.all(np.diff(ev) >= 0)  # ascending
        # A strict local minimum, by the margin tests/test_stability.cpp uses.
        assert ev[0] > 0, (name, stage, ev)
    # The k smallest are the first k of the whole spectrum.
    assert np.array_equal(r.stability("interlaced", k=3), r.stability("interlaced", k=6)[:3])


def test_stability_is_what_iss_check_curvature_prints(iss_binary, case_study, case_study_result, tmp_path):
    p = tmp_path / "r.json"
    case_study_result.save(p)
    out = subprocess.run([iss_binary, "check", "--curvature", str(scene_path("case-study-v1")), str(p)], check=True,
                         capture_output=True, text=True).stdout
    for stage in iss.STAGES:
        m = re.search(rf"^  {stage} +reduced Hessian \((\d+) directions\) eigenvalues (\S+) \.\. (\S+):", out, re.M)
        assert m, out
        ev = case_study_result.stability(stage, k=int(m.group(1)))
        assert len(ev) == int(m.group(1))
        assert f"{ev[0]:.3e}" == m.group(2) and f"{ev[-1]:.3e}" == m.group(3)


def test_moments_are_stiffness_times_curvature(case_study, case_study_result):
    f = case_study_result.internal_forces("interlaced")
    for s, spec in zip(f.strands, case_study.strands):
        shape = case_study_result.stage("interlaced").strand(s.id)
        B1, B2, GJ = shape.stiffness
        n = spec.edges
        assert s.moment_m1.shape == (n - 1,) and s.axial_force.shape == (n,)
        np.testing.assert_allclose(s.moment_m1, B2 * s.curvature_m1, rtol=1e-15)
        np.testing.assert_allclose(s.moment_m2, B1 * s.curvature_m2, rtol=1e-15)
        np.testing.assert_allclose(s.twisting_moment, GJ * s.twist_rate, rtol=1e-15)
        # Stages II and III clamp edges 0 and n-1: no length constraint, no axial force there.
        assert np.isnan(s.axial_force[0]) and np.isnan(s.axial_force[-1])
        assert np.all(np.isfinite(s.axial_force[1:-1]))
    # The multipliers are the verdict's: they leave its KKT residual.
    assert f.multiplier_residual == pytest.approx(case_study_result.stage("interlaced").kkt_residual, rel=1e-6)


def _elastica_thrust_errors(edges):
    """Solves the case study's strands as pinned-pinned elasticas of `edges` edges and returns, per
    strand, the thrust's spread along the strand and the largest relative error of M = H z."""
    scene = iss.Scene.load(scene_path("case-study-v1"))
    for s in scene.strands:
        s.edges = edges
    scene.crossings = []
    r = iss.solve(scene, stages=["elastica"])
    f = r.internal_forces("elastica")
    out = []
    for shape, forces in zip(r.stage("elastica").strands, f.strands):
        x = shape.vertices
        chord = (x[-1] - x[0]) / np.linalg.norm(x[-1] - x[0])
        t = np.diff(x, axis=0)
        t /= np.linalg.norm(t, axis=1)[:, None]
        H = -forces.axial_force / (t @ chord)  # per edge
        assert np.all(forces.axial_force < 0)  # an arch is in compression
        height = x[1:-1, 2] - x[0, 2]
        # Bending about the width axis m1 (horizontal) only: no out-of-plane moment, no twist.
        assert np.max(np.abs(forces.moment_m2)) < 1e-9 * np.max(np.abs(forces.moment_m1))
        assert np.max(np.abs(forces.twisting_moment)) < 1e-9 * np.max(np.abs(forces.moment_m1))
        # Untwisted and planar, both edges of a vertex see the same curvature, so the moments' energy
        # 1/2 sum M k e-bar is the strand's energy, to rounding.
        e = 0.5 * shape.rest_edge_length * np.sum(forces.moment_m1 * forces.curvature_m1)
        assert e == pytest.approx(shape.energy, rel=1e-12)
        out.append((np.ptp(H) / np.mean(H), np.max(np.abs(np.abs(forces.moment_m1) / (np.mean(H) * height) - 1))))
    return out


def test_axial_force_of_the_elastica_is_its_thrust():
    # A pinned-pinned elastica carries only a thrust H along its chord, so every edge's axial force is
    # -H cos(phi), phi its angle to the chord, and the bending moment at a vertex is H times its
    # height above the chord. The axial forces come from the multipliers, the moments from the
    # curvatures: this checks one against the other. The thrust is one number along the discrete
    # strand (exact: the discrete equilibrium); M = H z holds to the discretisation's O(1/n^2).
    coarse, fine = _elastica_thrust_errors(50), _elastica_thrust_errors(100)
    for (spread_c, err_c), (spread_f, err_f) in zip(coarse, fine):
        assert spread_c < 1e-9 and spread_f < 1e-9
        assert err_f < 1e-3
        assert 3.0 < err_c / err_f < 5.0  # second order: halving the edge length quarters the error


def test_what_needs_a_scene_says_so(case_study_result, tmp_path):
    p = tmp_path / "r.json"
    case_study_result.save(p)
    r = iss.Result.load(p)
    with pytest.raises(ValueError, match="needs the scene"):
        r.internal_forces("interlaced")
    with pytest.raises(KeyError):
        case_study_result.stability("nonsense")


def test_support_clamp_force_is_one_vector_along_a_free_strand():
    # With no load between its supports a strand carries one force vector F through every edge, so
    # the axial forces are N_j = F . t^j. Under the support clamp every edge has a length constraint
    # and an axial force, the end edges' including their support stencils' length sensitivity
    # (docs/python.md): a missing term there would leave edges 0 and n-1 off the fitted F.
    scene = iss.Scene.load(scene_path("case-study-v1-consistent"))
    assert all(s.clamp == "support" for s in scene.strands)
    scene.crossings = []
    r = iss.solve(scene, stages=["elastica", "twisted"])
    assert r.converged
    f = r.internal_forces("twisted")
    for shape, forces in zip(r.stage("twisted").strands, f.strands):
        t = np.diff(shape.vertices, axis=0)
        t /= np.linalg.norm(t, axis=1)[:, None]
        N = forces.axial_force
        assert np.all(np.isfinite(N))
        F, *_ = np.linalg.lstsq(t, N, rcond=None)
        assert np.max(np.abs(t @ F - N)) < 1e-6 * np.max(np.abs(N))
