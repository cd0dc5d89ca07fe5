#include "internal_forces.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>
#include <stdexcept>

#include "iss/dense_multipliers.hpp"
#include "iss/pipeline.hpp"
#include "iss/stages.hpp"

namespace iss::python {

StrandForces strand_moments(const std::string& id, const StrandGeometry& g) {
  const int n = static_cast<int>(g.directors.size());
  const double eb = g.rest_edge_length;
  const auto& k = g.stiffness;
  std::vector<Vec3> e(n), t(n), m1(n), m2(n);
  for (int j = 0; j < n; ++j) {  // as geometry_energy (core/free_energy.cpp) builds the frames
    e[j] = g.vertices[j + 1] - g.vertices[j];
    t[j] = e[j].normalized();
    m1[j] = (g.directors[j] - g.directors[j].dot(t[j]) * t[j]).normalized();
    m2[j] = t[j].cross(m1[j]);
  }
  StrandForces f;
  f.id = id;
  for (int i = 1; i < n; ++i) {
    const Vec3 kb = 2.0 * e[i - 1].cross(e[i]) / (eb * eb + e[i - 1].dot(e[i]));
    // The energy's derivative with respect to a vertex's integrated curvature, summed over its two
    // edges' views (1/(2 l-bar) per view, l-bar = 2 e-bar), is the stiffness times the mean of the
    // two views over e-bar: that is the moment.
    const double k1 = 0.5 * (kb.dot(m1[i - 1]) + kb.dot(m1[i])) / eb;
    const double k2 = 0.5 * (kb.dot(m2[i - 1]) + kb.dot(m2[i])) / eb;
    const double rate = discrete_twist(t[i - 1], t[i], m1[i - 1], m1[i]) / eb;
    f.curvature_m1.push_back(k1);
    f.curvature_m2.push_back(k2);
    f.twist_rate.push_back(rate);
    f.moment_m1.push_back(k.B2 * k1);  // about the width axis: the soft, out-of-plane bending
    f.moment_m2.push_back(k.B1 * k2);  // about the panel normal: the stiff, in-plane bending
    f.twisting_moment.push_back(k.beta * rate);
  }
  return f;
}

// dE/d|e^j| at fixed edge directions and frames: the bending energy's sensitivity to the length of
// edge j, through the curvature binormals of its end vertices (docs/python.md, "Axial force").
// With P = |e^{i-1}| |e^i| and c = t^{i-1} . t^i, (kappa b)_i = 2 P (t^{i-1} x t^i) / (e-bar^2 + P c),
// and E_i is quadratic in it, so dE_i/d|e^j| = 2 E_i e-bar^2 / (|e^j| (e-bar^2 + P c)).
std::vector<double> bending_length_sensitivity(const StrandGeometry& g) {
  const int n = static_cast<int>(g.directors.size());
  const double eb = g.rest_edge_length, lbar = 2.0 * eb;
  const auto& k = g.stiffness;
  std::vector<Vec3> e(n), t(n), m1(n), m2(n);
  std::vector<double> len(n);
  for (int j = 0; j < n; ++j) {
    e[j] = g.vertices[j + 1] - g.vertices[j];
    len[j] = e[j].norm();
    t[j] = e[j] / len[j];
    m1[j] = (g.directors[j] - g.directors[j].dot(t[j]) * t[j]).normalized();
    m2[j] = t[j].cross(m1[j]);
  }
  std::vector<double> d(n, 0.0);
  for (int i = 1; i < n; ++i) {
    const double denom = eb * eb + e[i - 1].dot(e[i]);
    const Vec3 kb = 2.0 * e[i - 1].cross(e[i]) / denom;
    double Ei = 0;
    for (int j = i - 1; j <= i; ++j) {
      const double w1 = kb.dot(m2[j]), w2 = -kb.dot(m1[j]);
      Ei += (k.B1 * w1 * w1 + k.B2 * w2 * w2) / (2.0 * lbar);
    }
    for (int j = i - 1; j <= i; ++j) d[j] += 2.0 * Ei * eb * eb / (len[j] * denom);
  }
  // A support stencil (support_stencil.hpp) is the same with a virtual edge e-bar T of fixed length.
  for (StrandEnd end : {StrandEnd::Start, StrandEnd::End}) {
    if (!g.support(end)) continue;
    const int j = end == StrandEnd::Start ? 0 : n - 1;
    const double Eb = support_stencil_energy(g, end, e[j], t[j], m1[j], m2[j]).bending;
    d[j] += 2.0 * Eb * eb / (len[j] * (eb + e[j].dot(g.support(end)->tangent)));
  }
  return d;
}

StageForces stage_forces(const Scene& scene, const LoadedResult& r, size_t stage) {
  if (stage >= r.stages.size()) throw std::out_of_range("stage_forces: no such stage");
  const size_t ns = scene.strands.size();
  const StrandModels models(scene);
  std::vector<std::vector<double>> fixed_source(ns);
  for (size_t s = 0; s < ns; ++s) fixed_source[s] = elastica_start(scene.strands[s], models.rods[s]);
  if (stage > 0) fixed_source = dofs_from_geometry(models, r.stages[0].geometry);  // later stages: stage I's shape
  const LoadedStage& st = r.stages[stage];
  if (st.geometry.size() != ns) throw std::invalid_argument("stage_forces: the result's strands are not the scene's");
  std::vector<SceneOverlap> overlaps;
  if (st.kind == StageKind::Interlaced) {
    const auto q_twisted = stage > 0 ? dofs_from_geometry(models, r.stages[stage - 1].geometry) : fixed_source;
    overlaps = select_overlaps(scene, models, q_twisted);
  }
  std::vector<int> all(ns);
  std::iota(all.begin(), all.end(), 0);
  const auto q = dofs_from_geometry(models, st.geometry);
  StageProblem p = make_stage(st.kind, scene, models, all, fixed_source, q, overlaps, r.overlap);

  const int n = p.num_variables(), m = p.num_constraints();
  std::vector<double> x(n);
  p.start_point(x);  // the stage is built at the result's geometry
  const DenseMultipliers d = dense_multipliers(p, x);  // the verdict's least-squares multipliers
  const Eigen::VectorXd& gv = d.gradient;
  const Eigen::VectorXd& lambda = d.lambda;
  const Eigen::MatrixXd& A = d.jacobian;

  StageForces out;
  const Eigen::VectorXd res = m > 0 ? Eigen::VectorXd(gv + A.transpose() * lambda) : Eigen::VectorXd(gv);
  out.multiplier_residual = (n > 0 ? res.lpNorm<Eigen::Infinity>() : 0.0) / std::max(1.0, n > 0 ? gv.lpNorm<Eigen::Infinity>() : 0.0);
  for (size_t s = 0; s < ns; ++s) {
    out.strands.push_back(strand_moments(st.ids[s], st.geometry[s]));
    out.strands.back().axial_force.assign(st.geometry[s].directors.size(), std::numeric_limits<double>::quiet_NaN());
  }
  std::vector<std::vector<double>> sensitivity;
  for (size_t s = 0; s < ns; ++s) {  // with the supports' frames of a support clamp
    StrandGeometry g = st.geometry[s];
    g.start_support = p.system().rods[s].parameters().start_support;
    g.end_support = p.system().rods[s].parameters().end_support;
    sensitivity.push_back(bending_length_sensitivity(g));
  }
  const auto& cs = p.constraint_set();
  const auto& row_block = cs.row_block();
  for (int row = 0; row < m; ++row) {
    const int b = row_block[row];
    if (row > 0 && row_block[row - 1] == b) continue;  // the block's first row
    const ConstraintDescriptor d = cs.blocks()[b]->describe();
    if (d.kind != ConstraintKind::EdgeLength) continue;
    // With |e^j| - e-bar = 0 and L = E + lambda^T c, stationarity in the edge vector e^j reads
    // F^j = dE/de^j + lambda_j t^j, F^j the force the strand beyond edge j exerts through it; its
    // component along t^j is the axial force, lambda_j + dE/d|e^j| (positive: tension).
    out.strands[static_cast<size_t>(d.rod)].axial_force[static_cast<size_t>(d.index)] =
        lambda[row] + sensitivity[static_cast<size_t>(d.rod)][static_cast<size_t>(d.index)];
  }
  return out;
}

}  // namespace iss::python
