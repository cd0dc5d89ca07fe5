#include "iss/result_io.hpp"

#include <limits>

#include <cmath>

namespace iss {

using nlohmann::json;

namespace {
// JSON has no NaN or infinity: a non-finite number is written as null (formats.md's numbers are
// finite otherwise), and readers take null as "not a finite number".
json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
json vec(const Vec3& v) { return json::array({num(v[0]), num(v[1]), num(v[2])}); }
json energy_json(const RodEnergy& e) {
  return {{"bending", num(e.bending)}, {"twisting", num(e.twisting)}, {"total", num(e.total())}};
}
// The accuracy block of `iss solve --accuracy` (docs/output-files.md).
json accuracy_json(const AccuracyReport& a) {
  json levels = json::array();
  for (const auto& l : a.levels) {
    json e = json::object(), st = json::object();
    for (size_t k = 0; k < l.energies.size(); ++k) {
      const char* stage = to_string(static_cast<StageKind>(k + 1));
      e[stage] = num(l.energies[k]);
      st[stage] = num(l.stationarity[k]);
    }
    levels.push_back({{"edges", l.edges}, {"energies", e}, {"stationarity", st}, {"wall_time_s", l.wall_time_s},
                      {"elapsed_s", l.elapsed_s}});
  }
  json estimate = json::object();
  for (const auto& e : a.estimate)
    estimate[to_string(e.kind)] = {{"energy", num(e.energy)},        {"relative_error", num(e.relative_error)},
                                   {"order", num(e.order)},          {"uncertainty", num(e.uncertainty)},
                                   {"asymptotic", e.asymptotic}};
  return {{"target", a.target}, {"refinement", a.refinement}, {"levels", levels}, {"estimate", estimate}};
}
}  // namespace

json result_to_json(const PipelineResult& r) {
  json opts = {{"tol", r.options.tolerance},
               {"constraint_tol", r.options.constraint_tolerance},
               {"max_iter", r.options.max_iterations},
               {"time_limit_s", r.options.time_limit_s},
               {"lbfgs_history", r.options.lbfgs_history}};
  for (const auto& [k, v] : r.options.extra) opts[k] = v;
  // Only perturbed runs say so: unperturbed result files stay exactly as they were.
  if (r.start_perturbation != 0.0) {
    opts["start_perturbation"] = r.start_perturbation;
    opts["perturbation_seed"] = r.perturbation_seed;
  }
  json formulation = {{"frame", to_string(r.frame)}, {"overlap", to_string(r.overlap)}};
  if (r.planar_elastica) formulation["elastica"] = "planar";  // only then: other files stay as they were
  json stages = json::array();
  for (const auto& s : r.stages) {
    json strands = json::array();
    for (const auto& st : s.strands) {
      json V = json::array(), D = json::array();
      for (const auto& v : st.vertices) V.push_back(vec(v));
      for (const auto& d : st.directors) D.push_back(vec(d));
      strands.push_back({{"id", st.id},
                         {"rest_edge_length", num(st.rest_edge_length)},
                         {"bending_stiffness", {num(st.stiffness.B1), num(st.stiffness.B2)}},
                         {"twisting_stiffness", num(st.stiffness.beta)},
                         {"energy", energy_json(st.energy)},
                         {"vertices", V},
                         {"directors", D}});
    }
    json overlaps = json::array();
    for (const auto& o : s.overlaps) {
      json entry = {{"top", o.top}, {"bottom", o.bottom}, {"top_vertex", o.top_vertex},
                    {"bottom_vertex", o.bottom_vertex}, {"offset", o.offset}};
      if (o.point == CrossingPoint::Interpolated) {
        entry["crossing_point"] = to_string(o.point);
        entry["top_arc_length"] = num(o.top_arc_length);
        entry["bottom_arc_length"] = num(o.bottom_arc_length);
      }
      overlaps.push_back(entry);
    }
    json hist = json::array();
    for (const auto& h : s.history)
      hist.push_back({{"iteration", h.iteration}, {"energy", num(h.energy)}, {"max_constraint_violation", num(h.max_violation)},
                      {"time_s", h.time_s}, {"evaluations", h.evaluations}});
    const auto& e = s.evaluations;
    stages.push_back({{"stage", to_string(s.kind)},
                      {"status", to_string(s.status)},
                      {"iterations", s.iterations},
                      {"subproblems", s.subproblems},
                      {"largest_subproblem_iterations", s.largest_subproblem_iterations},
                      {"edge_iterations", s.edge_iterations},
                      {"evaluations", {{"energy", e.energy}, {"gradient", e.gradient}, {"constraints", e.constraints},
                                       {"jacobian", e.jacobian}, {"hessian", e.hessian}}},
                      {"wall_time_s", s.wall_time_s},
                      {"energy", energy_json(s.energy)},
                      {"max_constraint_violation", num(s.max_violation)},
                      {"kkt_residual", num(s.kkt_residual)},
                      {"stationarity", num(s.stationarity)},
                      {"stationarity_floor", num(s.stationarity_floor)},
                      {"stable", s.stable},
                      {"solver_exit", to_string(s.solver_exit)},
                      {"solver_message", s.solver_message},
                      {"strands", strands},
                      {"overlaps", overlaps},
                      {"history", hist}});
  }
  json out = {{"format", "iss-result/1"},
              {"scene", r.scene},
              {"solver", {{"name", r.solver}, {"options", opts}}},
              {"formulation", formulation},
              {"stages", stages}};
  if (r.accuracy) out["accuracy"] = accuracy_json(*r.accuracy);  // only --accuracy runs: other files stay as they were
  return out;
}

PipelineResult to_pipeline_result(const LoadedResult& r) {
  PipelineResult out;
  out.scene = r.scene;
  out.solver = r.solver;
  out.options = r.options;
  out.overlap = r.overlap;
  out.frame = r.frame;
  out.start_perturbation = r.start_perturbation;
  out.perturbation_seed = r.perturbation_seed;
  out.planar_elastica = r.planar_elastica;
  for (const auto& ls : r.stages) {
    StageResult st;
    st.kind = ls.kind;
    st.status = ls.status;
    st.solver_message = ls.solver_message;
    st.solver_exit = ls.solver_exit;
    st.iterations = ls.iterations;
    st.subproblems = ls.subproblems;
    st.largest_subproblem_iterations = ls.largest_subproblem_iterations;
    st.edge_iterations = ls.edge_iterations;
    st.evaluations = ls.evaluations;
    st.wall_time_s = ls.wall_time_s;
    st.energy = ls.energy;
    st.max_violation = ls.max_violation;
    st.kkt_residual = ls.kkt_residual;
    st.stationarity = ls.stationarity;
    st.stationarity_floor = ls.stationarity_floor;
    st.stable = ls.stable;
    for (size_t s = 0; s < ls.geometry.size(); ++s) {
      const auto& g = ls.geometry[s];
      StrandResult sr;
      sr.id = ls.ids[s];
      sr.rest_edge_length = g.rest_edge_length;
      sr.stiffness = g.stiffness;
      sr.vertices = g.vertices;
      sr.directors = g.directors;
      sr.energy = s < ls.strand_energy.size() ? ls.strand_energy[s] : geometry_energy(g);
      st.strands.push_back(std::move(sr));
    }
    st.overlaps = ls.overlaps;
    st.history = ls.history;
    out.stages.push_back(std::move(st));
  }
  return out;
}

}  // namespace iss
