#include "iss/accuracy.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace iss {

namespace {

// log2 of the ratio of successive differences, NaN when the differences do not shrink monotonically.
double observed_order(double a, double b, double c) {
  const double d1 = a - b, d2 = b - c;
  if (d2 == 0.0 || !(d1 / d2 > 1.0)) return std::nan("");
  return std::log2(d1 / d2);
}

double extrapolate(double b, double c, double p) { return c + (c - b) / (std::exp2(p) - 1.0); }

}  // namespace

RichardsonEstimate richardson(std::span<const double> e) {
  const size_t n = e.size();
  if (n < 4) throw std::invalid_argument("richardson: needs the energies of at least 4 levels");
  RichardsonEstimate r;
  r.order = observed_order(e[n - 3], e[n - 2], e[n - 1]);
  r.previous_order = observed_order(e[n - 4], e[n - 3], e[n - 2]);
  r.asymptotic = std::isfinite(r.order) && std::isfinite(r.previous_order) &&
                 std::abs(r.order - r.previous_order) <= kOrderAgreement;
  if (!std::isfinite(r.order)) {
    r.limit = e[n - 1];
    r.uncertainty = std::abs(e[n - 1] - e[n - 2]);
    return r;
  }
  r.limit = extrapolate(e[n - 2], e[n - 1], r.order);
  const double coarser = std::isfinite(r.previous_order) ? extrapolate(e[n - 3], e[n - 2], r.previous_order) : e[n - 2];
  r.uncertainty = std::abs(r.limit - coarser);
  return r;
}

bool AccuracyOptions::IsValid(std::string* why) const {
  auto no = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(target > 0.0 && target < 1.0)) return no("the target relative error must lie in (0, 1)");
  if (max_levels < 4) return no("at least 4 levels are needed (Richardson with an observed order and its uncertainty)");
  if (max_levels > 12) return no("more than 12 levels (4096 times the edges) is beyond any budget");
  return true;
}

AccuracyRun run_accuracy_pipeline(const Scene& scene, const std::string& solver_name, const SolveFunction& solve,
                                  const PipelineOptions& options, const AccuracyOptions& accuracy) {
  std::string why;
  if (!accuracy.IsValid(&why)) throw std::invalid_argument("run_accuracy_pipeline: " + why);
  AccuracyRun run;
  AccuracyReport report;
  report.target = accuracy.target;
  PipelineResult previous;
  for (int l = 0; l < accuracy.max_levels; ++l) {
    Scene level = scene;
    for (auto& s : level.strands) s.edges <<= l;
    PipelineOptions o = options;
    if (l > 0) o.start = &previous;
    const Stopwatch clock;
    PipelineResult r = run_pipeline(level, solver_name, solve, o);
    AccuracyLevel lv;
    lv.elapsed_s = clock.seconds();
    lv.edges = level.strands.empty() ? 0 : level.strands[0].edges;
    for (const auto& st : r.stages) {
      lv.energies.push_back(st.energy.total());
      lv.stationarity.push_back(st.stationarity);
      lv.wall_time_s += st.wall_time_s;
    }
    report.levels.push_back(lv);
    report.refinement = 1 << l;
    if (options.log) {
      std::ostringstream m;
      m.precision(12);
      m << "accuracy level " << l << ": " << lv.edges << " edges, energies";
      for (double e : lv.energies) m << " " << e;
      options.log(m.str());
    }
    const bool converged = r.all_converged();
    previous = std::move(r);
    if (!converged) {
      run.message = "level " + std::to_string(l) + " (" + std::to_string(lv.edges) +
                    " edges) did not converge by the verdict, so its energies cannot be extrapolated";
      break;
    }
    if (l < 3) continue;
    report.estimate.clear();
    bool all_within = true;
    std::ostringstream not_yet;
    for (size_t k = 0; k < previous.stages.size(); ++k) {
      std::vector<double> e;
      for (const auto& L : report.levels) e.push_back(L.energies[k]);
      const auto rich = richardson(e);
      AccuracyEstimate est;
      est.kind = previous.stages[k].kind;
      est.asymptotic = rich.asymptotic;
      est.energy = rich.limit;
      est.order = rich.order;
      est.uncertainty = rich.uncertainty;
      const double scale = std::abs(rich.limit);
      est.relative_error = (std::abs(e.back() - rich.limit) + rich.uncertainty) / scale + lv.stationarity[k];
      report.estimate.push_back(est);
      all_within = all_within && rich.asymptotic && est.relative_error <= accuracy.target;
      if (!rich.asymptotic)
        not_yet << (not_yet.tellp() > 0 ? "; " : "") << to_string(est.kind) << ": no asymptotic regime (observed orders "
                << rich.previous_order << ", " << rich.order << ")";
      else if (est.relative_error > accuracy.target)
        not_yet << (not_yet.tellp() > 0 ? "; " : "") << to_string(est.kind) << ": estimated error " << est.relative_error
                << " above the target";
    }
    if (all_within) {
      run.reached = true;
      break;
    }
    run.message = "not reached within " + std::to_string(accuracy.max_levels) + " levels (" + std::to_string(lv.edges) +
                  " edges): " + not_yet.str();
  }
  if (report.levels.size() < 4 && run.message.empty())
    run.message = "fewer than 4 levels were solved, so no error can be estimated";
  if (run.reached) run.message.clear();
  run.result = std::move(previous);
  run.result.accuracy = std::move(report);
  return run;
}

}  // namespace iss
