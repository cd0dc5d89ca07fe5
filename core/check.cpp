#include "iss/check.hpp"

#include <cmath>
#include <sstream>

namespace iss {

namespace {
bool close(double a, double b, double rel, double abs) { return std::abs(a - b) <= abs + rel * std::max(std::abs(a), std::abs(b)); }
std::string fmt(double v) {
  std::ostringstream o;
  o.precision(12);
  o << v;
  return o.str();
}
}  // namespace

CheckReport check_result(const Scene& scene, const LoadedResult& r, const VerdictTolerances& tol) {
  CheckReport rep;
  auto bad = [&](const std::string& m) { rep.mismatches.push_back(m); };
  if (r.refinement != 1) {  // an `iss solve --accuracy` result: the scene at its finest level
    Scene fine = scene;
    for (auto& s : fine.strands) s.edges *= r.refinement;
    LoadedResult same = r;
    same.refinement = 1;
    return check_result(fine, same, tol);
  }
  if (r.scene != scene.name) bad("result is for scene '" + r.scene + "', not '" + scene.name + "'");
  const size_t ns = scene.strands.size();
  const StrandModels models(scene);
  // Clamps from the scene for stage I, from stage I's shape after it; overlaps from the previous shape.
  std::vector<std::vector<double>> fixed_source(ns);
  for (size_t s = 0; s < ns; ++s) fixed_source[s] = elastica_start(scene.strands[s], models.rods[s]);
  std::vector<std::vector<double>> previous = fixed_source;
  for (size_t k = 0; k < r.stages.size(); ++k) {
    const auto& st = r.stages[k];
    const std::string where = std::string("stages[") + std::to_string(k) + "] (" + to_string(st.kind) + ")";
    if (static_cast<int>(st.kind) != static_cast<int>(k) + 1) {
      bad(where + ": stages must come in the order elastica, twisted, interlaced");
      return rep;
    }
    bool shape_ok = st.geometry.size() == ns;
    for (size_t s = 0; shape_ok && s < ns; ++s) {
      const auto& spec = scene.strands[s];
      const BishopRod& rod = models.rods[s];
      const auto& g = st.geometry[s];
      const auto& kk = rod.parameters().stiffness;
      shape_ok = st.ids[s] == spec.id && static_cast<int>(g.directors.size()) == spec.edges &&
                 close(g.rest_edge_length, rod.parameters().rest_edge_length, 1e-12, 0) &&
                 close(g.stiffness.B1, kk.B1, 1e-12, 0) && close(g.stiffness.B2, kk.B2, 1e-12, 0) &&
                 close(g.stiffness.beta, kk.beta, 1e-12, 0);
      if (!shape_ok) bad(where + ": strand " + std::to_string(s) + " does not match the scene's strand '" + spec.id + "'");
    }
    if (!shape_ok) return rep;
    std::vector<SceneOverlap> overlaps;
    if (st.kind == StageKind::Interlaced) {
      try {
        overlaps = select_overlaps(scene, models, previous);
      } catch (const SceneError& e) {
        bad(where + ": " + e.what());
        return rep;
      }
      bool same = overlaps.size() == st.overlaps.size();
      for (size_t i = 0; same && i < overlaps.size(); ++i) {
        const auto& a = overlaps[i];
        const auto& b = st.overlaps[i];
        same = scene.strands[a.top].id == b.top && scene.strands[a.bottom].id == b.bottom &&
               a.top_vertex == b.top_vertex && a.bottom_vertex == b.bottom_vertex && a.offset == b.offset &&
               a.point == b.point;
        if (same && a.point == CrossingPoint::Interpolated) {
          const auto& ta = scene.strands[a.top];
          const auto& ba = scene.strands[a.bottom];
          same = close(a.top_sigma * ta.length / ta.edges, b.top_arc_length, 1e-12, 1e-12 * ta.length) &&
                 close(a.bottom_sigma * ba.length / ba.edges, b.bottom_arc_length, 1e-12, 1e-12 * ba.length);
        }
      }
      if (!same) bad(where + ": overlaps differ from the crossings' selection on the stage II shape");
    }
    const auto a = assess_stage(st.kind, scene, models, fixed_source, st.geometry, overlaps, r.overlap, tol);
    if (!close(a.total.bending, st.energy.bending, 1e-9, 1e-12))
      bad(where + ": bending energy " + fmt(st.energy.bending) + " J in the file, recomputed " + fmt(a.total.bending));
    if (!close(a.total.twisting, st.energy.twisting, 1e-9, 1e-12))
      bad(where + ": twisting energy " + fmt(st.energy.twisting) + " J in the file, recomputed " + fmt(a.total.twisting));
    for (size_t s = 0; s < st.strand_energy.size() && s < ns; ++s)
      if (!close(a.energies[s].total(), st.strand_energy[s].total(), 1e-9, 1e-12))
        bad(where + ": energy of strand " + scene.strands[s].id + " " + fmt(st.strand_energy[s].total()) +
            " J in the file, recomputed " + fmt(a.energies[s].total()));
    if (!close(a.max_violation, st.max_violation, 1e-6, 1e-12))
      bad(where + ": max constraint violation " + fmt(st.max_violation) + " in the file, recomputed " + fmt(a.max_violation));
    if (!close(a.verdict.kkt_residual, st.kkt_residual, 1e-6, 1e-12))
      bad(where + ": KKT residual " + fmt(st.kkt_residual) + " in the file, recomputed " + fmt(a.verdict.kkt_residual));
    // The measure is recomputed from the same numbers in the same way: it agrees closely, and a
    // stationarity far below the tolerance may differ more in relative terms.
    if (!close(a.verdict.stationarity.measure, st.stationarity, 1e-6, 1e-3 * tol.stationarity))
      bad(where + ": stationarity " + fmt(st.stationarity) + " in the file, recomputed " +
          fmt(a.verdict.stationarity.measure));
    if ((st.status == StageStatus::Converged) != a.verdict.converged())
      bad(where + ": status '" + to_string(st.status) + "' but the recomputed verdict is " +
          (a.verdict.converged() ? "converged" : "not converged"));
    std::ostringstream line;
    line << to_string(st.kind) << ": " << to_string(st.status) << ", E = " << fmt(a.total.total()) << " J, violation "
         << a.max_violation << ", stationarity " << a.verdict.stationarity.measure << ", KKT "
         << a.verdict.kkt_residual;
    rep.lines.push_back(line.str());
    rep.stages.push_back(a);
    previous = dofs_from_geometry(models, st.geometry);
    if (st.kind == StageKind::Elastica) fixed_source = previous;
  }
  return rep;
}

}  // namespace iss
