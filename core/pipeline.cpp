#include "iss/pipeline.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <functional>
#include <future>
#include <mutex>
#include <thread>
#include <limits>
#include <numeric>
#include <sstream>
#include <system_error>

#include "iss/edge_stage_problem.hpp"
#include "iss/refinement.hpp"
#include "iss/planar_elastica_problem.hpp"
#include "iss/reference_stage_problem.hpp"
#include "iss/stability.hpp"
#include "iss/stage_cache.hpp"

namespace iss {

Verdict assess_start(StageProblem& stage, int edges, const VerdictTolerances& tol) {
  std::vector<double> x(stage.num_variables());
  stage.start_point(x);
  // Frames taken at the start point make it the start point of the measured problem too.
  std::unique_ptr<Problem> measured;
  if (edges > kEdgeUnknownsAbove) measured = std::make_unique<EdgeStageProblem>(stage);
  else measured = std::make_unique<ReferenceStageProblem>(stage);
  std::vector<double> xm(measured->num_variables());
  measured->start_point(xm);
  return assess_point(stage, x, tol, measured.get(), xm);
}

Frame hessian_frame(const Scene& scene) {
  for (const auto& s : scene.strands)
    if (s.edges > kEdgeUnknownsAbove) return Frame::Edges;
  return Frame::Reference;
}

bool PipelineResult::all_converged() const {
  return std::all_of(stages.begin(), stages.end(), [](const StageResult& s) { return s.status == StageStatus::Converged; });
}

std::vector<std::vector<double>> dofs_from_geometry(const StrandModels& models,
                                                    const std::vector<StrandGeometry>& geometry) {
  std::vector<std::vector<double>> q;
  for (size_t s = 0; s < models.rods.size(); ++s)
    q.push_back(bishop_dofs_from_geometry(models.rods[s], geometry[s].vertices, geometry[s].directors));
  return q;
}

std::vector<std::vector<double>> dofs_from_geometry(const Scene& scene, const std::vector<StrandGeometry>& geometry) {
  return dofs_from_geometry(StrandModels(scene), geometry);
}

std::vector<SceneOverlap> select_overlaps(const Scene& scene, const std::vector<std::vector<double>>& q) {
  return select_overlaps(scene, StrandModels(scene), q);
}

std::vector<SceneOverlap> select_overlaps(const Scene& scene, const StrandModels& models,
                                          const std::vector<std::vector<double>>& q) {
  std::vector<SceneOverlap> out;
  for (size_t c = 0; c < scene.crossings.size(); ++c) {
    const auto& cr = scene.crossings[c];
    std::vector<int> idx, vtx;
    std::vector<double> sigma;
    for (const auto& id : cr.order) {
      const int s = scene.strand_index(id);
      const BishopRod& rod = models.rods[s];
      const int n = rod.edges();
      std::ostringstream m;
      if (cr.point == CrossingPoint::Interpolated) {
        if (n < 4) {  // its cubic interpolation needs four vertices and four edges (overlap_kernels.hpp)
          m << "strand " << id << " has " << n << " edges; an interpolated crossing needs at least 4";
          throw SceneError(scene.source, "crossings[" + std::to_string(c) + "].crossing_point", m.str());
        }
        // Outside the end edges, which stages II and III clamp (docs/model.md, "III. Interlaced").
        const double x = closest_material_coordinate(rod, q[s], cr.handle);
        if (x <= 1.0 || x >= n - 1.0) {
          m << "the point of strand " << id << " closest to the handle (after stage II) is at arc length "
            << x * rod.parameters().rest_edge_length << " m of " << scene.strands[s].length
            << " m, on a clamped end edge; move the handle towards the middle of the strand";
          throw SceneError(scene.source, "crossings[" + std::to_string(c) + "].handle", m.str());
        }
        sigma.push_back(x);
        vtx.push_back(static_cast<int>(std::floor(x)));
      } else {
        const int v = nearest_vertex(rod, q[s], cr.handle);
        if (v <= 1 || v >= n - 1) {
          m << "the vertex of strand " << id << " nearest to the handle (after stage II) is vertex " << v
            << " of 0.." << n << ", which is clamped; move the handle towards the middle of the strand";
          throw SceneError(scene.source, "crossings[" + std::to_string(c) + "].handle", m.str());
        }
        sigma.push_back(v);
        vtx.push_back(v);
      }
      idx.push_back(s);
    }
    for (size_t k = 0; k + 1 < idx.size(); ++k) {
      SceneOverlap o{static_cast<int>(c), idx[k], idx[k + 1], vtx[k], vtx[k + 1], cr.offset};
      o.point = cr.point;
      if (cr.point == CrossingPoint::Interpolated) o.top_sigma = sigma[k], o.bottom_sigma = sigma[k + 1];
      out.push_back(o);
    }
  }
  return out;
}

StageAssessment assess_stage(StageKind kind, const Scene& scene, const std::vector<std::vector<double>>& fixed_source,
                             const std::vector<StrandGeometry>& geometry, const std::vector<SceneOverlap>& overlaps,
                             OverlapForm form, const VerdictTolerances& tol) {
  return assess_stage(kind, scene, StrandModels(scene), fixed_source, geometry, overlaps, form, tol);
}

StageAssessment assess_stage(StageKind kind, const Scene& scene, const StrandModels& models,
                             const std::vector<std::vector<double>>& fixed_source,
                             const std::vector<StrandGeometry>& geometry, const std::vector<SceneOverlap>& overlaps,
                             OverlapForm form, const VerdictTolerances& tol) {
  std::vector<int> all(scene.strands.size());
  std::iota(all.begin(), all.end(), 0);
  const auto q = dofs_from_geometry(models, geometry);
  StageProblem p = make_stage(kind, scene, models, all, fixed_source, q, overlaps, form);
  std::vector<double> qfull;
  for (const auto& qs : q) qfull.insert(qfull.end(), qs.begin(), qs.end());
  StageAssessment a;
  int longest = 0;
  for (const auto& s : scene.strands) longest = std::max(longest, s.edges);
  a.verdict = assess_start(p, longest, tol);
  // A first-order point the inertia does not certify: the dense reduced Hessian decides, where it is
  // affordable (it is rarely needed: at saddles, and where the KKT matrix is badly conditioned).
  if (a.verdict.second_order == Verdict::SecondOrder::Unchecked && a.verdict.finite && a.verdict.feasible &&
      a.verdict.stationary && p.num_variables() <= kDenseSecondOrderLimit) {
    const ReducedCurvature rc = stage_reduced_curvature(kind, scene, models, fixed_source, geometry, overlaps, form);
    a.verdict.second_order = rc.strict_minimum() ? Verdict::SecondOrder::Minimum : Verdict::SecondOrder::NotMinimum;
  }
  // A moved clamp is a violated constraint too (it is eliminated from the variables, not absent).
  const double dev = p.fixed_dof_deviation(qfull);
  a.max_violation = std::max(a.verdict.max_violation, dev);
  a.verdict.max_violation = a.max_violation;
  a.verdict.feasible = a.verdict.feasible && dev <= tol.feasibility;
  for (size_t s = 0; s < geometry.size(); ++s) {
    // The strand's energy from its geometry and its supports' frames (those of a support clamp).
    StrandGeometry g = geometry[s];
    g.start_support = p.system().rods[s].parameters().start_support;
    g.end_support = p.system().rods[s].parameters().end_support;
    a.energies.push_back(geometry_energy(g));
    a.total.bending += a.energies.back().bending;
    a.total.twisting += a.energies.back().twisting;
  }
  return a;
}

namespace {

// One subproblem's solve, with its own bookkeeping: the back-end's records as it reported them
// (iterations, energy and violation of this subproblem alone, times from its own start) and its
// counts. add_subsolve puts them into the stage afterwards, in subproblem order, so that a stage
// solved on several threads records exactly what it records on one.
struct SubSolve {
  std::vector<double> x;
  SolverReport report;
  std::vector<IterationRecord> history;  // evaluations: this subproblem's so far
  EvaluationCounts counts;
  int edges = 0;
  double seconds = 0;
};

SubSolve solve_subproblem(StageProblem& p, Frame frame, PlanarElasticaProblem* planar, const SolveFunction& solve,
                          const SolverOptions& opt) {
  Stopwatch clock;
  // In the other parametrisations, or as the planar elastica, the back-end solves the same stage in
  // other coordinates; its point is mapped back through the geometry.
  std::unique_ptr<ReferenceStageProblem> ref;
  std::unique_ptr<EdgeStageProblem> edges;
  if (frame == Frame::Reference && !planar) ref = std::make_unique<ReferenceStageProblem>(p);
  if (frame == Frame::Edges && !planar) edges = std::make_unique<EdgeStageProblem>(p);
  Problem& solved = planar  ? static_cast<Problem&>(*planar)
                    : ref   ? static_cast<Problem&>(*ref)
                    : edges ? static_cast<Problem&>(*edges)
                            : static_cast<Problem&>(p);
  CountingProblem counted(solved);
  SubSolve out;
  IterationObserver obs = [&](const IterationRecord& r) {
    out.history.push_back(r);
    out.history.back().evaluations = counted.counts().total();
  };
  try {
    out.report = solve(counted, opt, obs);
  } catch (const std::exception& e) {
    out.report.exit = SolverExit::Failure;
    out.report.message = std::string("back-end threw: ") + e.what();
  }
  out.x = out.report.x;
  if (static_cast<int>(out.x.size()) != solved.num_variables()) {  // a back-end that returned no point
    out.x.resize(solved.num_variables());
    solved.start_point(out.x);
    if (out.report.exit == SolverExit::Success) out.report.exit = SolverExit::Failure;
    out.report.message += " (no point returned; start point kept)";
  }
  if (ref) out.x = p.reduced_point(ref->bishop_full_point(out.x));
  if (edges) out.x = p.reduced_point(edges->bishop_full_point(out.x));
  if (planar) out.x = p.reduced_point(planar->bishop_point(out.x));  // one strand: its DOFs are the system's
  out.counts = counted.counts();
  for (const auto& rod : p.system().rods) out.edges += rod.edges();
  out.seconds = clock.seconds();
  return out;
}

// Appends a subproblem's solve to the stage's bookkeeping. Histories are recorded at stage level:
// energy and violation of the whole stage, with the other subproblems at their start (not yet
// solved) or final (solved) values, and times as if the subproblems had run one after another.
void add_subsolve(StageResult& stage, const SubSolve& sub, double energy_others, double violation_others,
                  double time_offset) {
  const int iteration_offset = stage.history.empty() ? 0 : stage.history.back().iteration + 1;
  const long eval_offset = stage.evaluations.total();
  for (IterationRecord s : sub.history) {
    s.iteration += iteration_offset;
    s.energy += energy_others;
    s.max_violation = std::max(s.max_violation, violation_others);
    s.time_s += time_offset;
    s.evaluations += eval_offset;
    stage.history.push_back(s);
  }
  const auto& c = sub.counts;
  stage.evaluations.energy += c.energy, stage.evaluations.gradient += c.gradient;
  stage.evaluations.constraints += c.constraints, stage.evaluations.jacobian += c.jacobian;
  stage.evaluations.hessian += c.hessian;
  stage.iterations += sub.report.iterations;
  stage.edge_iterations += static_cast<double>(sub.report.iterations) * sub.edges;
  stage.largest_subproblem_iterations = std::max(stage.largest_subproblem_iterations, sub.report.iterations);
}

// The threads a count asks for: itself, or the machine's cores for 0.
size_t thread_count(int threads) {
  return threads > 0 ? static_cast<size_t>(threads) : std::max(1u, std::thread::hardware_concurrency());
}

// Runs job(0 .. count-1) on up to `threads` threads (0: the machine's), each job once; jobs write
// only their own results. The first exception a job throws is rethrown here, after all have ended.
void run_jobs(size_t count, int threads, const std::function<void(size_t)>& job) {
  size_t workers = thread_count(threads);
  workers = std::min(workers, count);
  if (workers <= 1) {
    for (size_t k = 0; k < count; ++k) job(k);
    return;
  }
  std::atomic<size_t> next{0};
  std::mutex failure_mutex;
  std::exception_ptr failure;
  const auto work = [&] {
    for (size_t k; (k = next.fetch_add(1)) < count;) {
      try {
        job(k);
      } catch (...) {
        const std::lock_guard lock(failure_mutex);
        if (!failure) failure = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (size_t w = 0; w + 1 < workers; ++w) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
}

double point_violation(StageProblem& p, std::span<const double> x) {
  std::vector<double> c(p.num_constraints()), cl(p.num_constraints()), cu(p.num_constraints());
  p.constraints(x, c);
  p.constraint_bounds(cl, cu);
  return max_violation(c, cl, cu);
}

// Connected components of the overlap graph (strands without overlaps are not listed).
std::vector<std::vector<int>> overlap_components(size_t strands, const std::vector<SceneOverlap>& ov) {
  std::vector<int> parent(strands);
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> find = [&](int a) { return parent[a] == a ? a : parent[a] = find(parent[a]); };
  std::vector<bool> used(strands, false);
  for (const auto& o : ov) {
    parent[find(o.top)] = find(o.bottom);
    used[o.top] = used[o.bottom] = true;
  }
  std::vector<std::vector<int>> comps;
  std::vector<int> comp_of(strands, -1);
  for (size_t s = 0; s < strands; ++s) {
    if (!used[s]) continue;
    const int root = find(static_cast<int>(s));
    if (comp_of[root] < 0) comp_of[root] = static_cast<int>(comps.size()), comps.emplace_back();
    comps[comp_of[root]].push_back(static_cast<int>(s));
  }
  return comps;
}

// One subproblem's inputs: per strand of the group its clamps' source, its usual start and its warm
// start (warm empty: none given), the group's overlaps, and the digests of both starts.
struct GroupInputs {
  std::vector<std::vector<double>> fixed, start, warm;
  std::vector<SceneOverlap> overlaps;
  StageDigest usual_key, warm_key;
};

bool uses_planar_elastica(StageKind kind, const PipelineOptions& opt) {
  return kind == StageKind::Elastica && opt.planar_elastica && opt.frame != Frame::Edges;
}

std::vector<double> flatten(const std::vector<std::vector<double>>& parts) {
  std::vector<double> out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

// What every subproblem of a stage shares: the stage, the back-end and its options, and the
// parametrisation it is handed.
void add_solve_inputs(ContentHasher& h, StageKind kind, const std::string& solver_name, const PipelineOptions& opt) {
  h.add(static_cast<int>(kind)).add(solver_name);
  const SolverOptions& so = opt.solver;
  h.add(so.tolerance).add(so.constraint_tolerance).add(so.max_iterations).add(so.time_limit_s).add(so.lbfgs_history);
  h.add(static_cast<std::uint64_t>(so.extra.size()));
  for (const auto& [k, v] : so.extra) h.add(k).add(v);
  h.add(static_cast<int>(opt.frame)).add(uses_planar_elastica(kind, opt));
  if (kind == StageKind::Interlaced) h.add(static_cast<int>(opt.overlap));
}

// A strand's spec as far as stage `kind` depends on it (stage I does not see the twists or the clamp).
void add_strand(ContentHasher& h, StageKind kind, const StrandSpec& s) {
  h.add(s.id);
  for (int c = 0; c < 3; ++c) h.add(s.start[c]).add(s.end[c]);
  h.add(s.length).add(s.edges);
  const Material& m = s.material;
  h.add(m.youngs_modulus).add(m.poisson_ratio).add(m.width).add(m.thickness).add(static_cast<int>(m.torsion));
  if (kind != StageKind::Elastica) h.add(s.twist_start_deg).add(s.twist_end_deg).add(static_cast<int>(s.clamp));
}

StageDigest subproblem_digest(StageKind kind, const Scene& scene, const std::vector<int>& group, const GroupInputs& in,
                              const std::vector<std::vector<double>>& start, const std::string& solver_name,
                              const PipelineOptions& opt) {
  ContentHasher h;
  add_solve_inputs(h, kind, solver_name, opt);
  h.add(static_cast<std::uint64_t>(group.size()));
  for (size_t r = 0; r < group.size(); ++r) {
    add_strand(h, kind, scene.strands[group[r]]);
    h.add(std::span<const double>(in.fixed[r])).add(std::span<const double>(start[r]));
  }
  // Overlaps by position within the group: the crossing's index and the handle matter only through them.
  const auto local = [&](int s) { return static_cast<int>(std::find(group.begin(), group.end(), s) - group.begin()); };
  h.add(static_cast<std::uint64_t>(in.overlaps.size()));
  for (const auto& o : in.overlaps)
    h.add(local(o.top)).add(local(o.bottom)).add(o.top_vertex).add(o.bottom_vertex).add(o.offset)
        .add(static_cast<int>(o.point)).add(o.top_sigma).add(o.bottom_sigma);
  return h.digest();
}

// The whole stage from its usual starts: every group's usual digest, the strands carried unchanged,
// and what the verdict is measured with.
StageDigest stage_digest(StageKind kind, const Scene& scene, const std::vector<GroupInputs>& inputs,
                         const std::vector<bool>& in_group, const std::vector<std::vector<double>>& q_prev,
                         const std::vector<SceneOverlap>& overlaps, const std::string& solver_name,
                         const PipelineOptions& opt) {
  ContentHasher h;
  add_solve_inputs(h, kind, solver_name, opt);
  h.add(opt.verdict.feasibility).add(opt.verdict.stationarity);
  h.add(static_cast<std::uint64_t>(inputs.size()));
  for (const auto& in : inputs) h.add(in.usual_key);
  for (size_t s = 0; s < in_group.size(); ++s) {
    add_strand(h, kind, scene.strands[s]);
    if (!in_group[s]) h.add(std::span<const double>(q_prev[s]));
  }
  h.add(static_cast<std::uint64_t>(overlaps.size()));
  for (const auto& o : overlaps)
    h.add(o.crossing).add(o.top).add(o.bottom).add(o.top_vertex).add(o.bottom_vertex).add(o.offset)
        .add(static_cast<int>(o.point)).add(o.top_sigma).add(o.bottom_sigma);
  return h.digest();
}

// A solved stage waiting for its verdict, and what it is recorded with once the verdict is in.
struct PendingStage {
  StageResult stage;
  std::vector<StrandGeometry> geometry;
  std::vector<SceneOverlap> overlaps;
  SolverExit worst = SolverExit::Success;
  bool carried_only = false;  // no group solved: every strand carried from the previous stage
  bool store = false;         // into the stage cache under key
  StageDigest key;
  std::future<StageAssessment> assessment;
};

}  // namespace

PipelineResult run_pipeline(const Scene& scene, const std::string& solver_name, const SolveFunction& solve,
                            const PipelineOptions& options) {
  PipelineOptions opt = options;
  if (opt.edge_unknowns_for_long_strands && opt.frame == Frame::Reference && hessian_frame(scene) == Frame::Edges)
    opt.frame = Frame::Edges;
  PipelineResult result;
  result.scene = scene.name;
  result.solver = solver_name;
  result.options = opt.solver;
  result.overlap = opt.overlap;
  result.frame = opt.frame;
  result.start_perturbation = opt.start_perturbation;
  result.perturbation_seed = opt.perturbation_seed;
  result.planar_elastica = opt.planar_elastica;
  const size_t ns = scene.strands.size();
  const StrandModels models(scene);

  // Stage I's clamps come from the scene; its fixed source is the start itself.
  std::vector<std::vector<double>> q_prev(ns), q_fixed(ns);
  for (size_t s = 0; s < ns; ++s) q_prev[s] = q_fixed[s] = elastica_start(scene.strands[s], models.rods[s]);
  // The warm start's shape of strand s in stage `kind`, resampled to this scene's edges; empty when the
  // warm start has no such stage.
  const auto warm = [&](StageKind kind, size_t s) -> std::vector<double> {
    if (!opt.start) return {};
    for (const auto& st : opt.start->stages) {
      if (st.kind != kind) continue;
      if (st.strands.size() != ns || st.strands[s].id != scene.strands[s].id)
        throw std::invalid_argument("run_pipeline: the warm start's strands are not the scene's");
      StrandGeometry g;
      g.vertices = st.strands[s].vertices;
      g.directors = st.strands[s].directors;
      g.rest_edge_length = st.strands[s].rest_edge_length;
      g.stiffness = st.strands[s].stiffness;
      const auto r = resample_strand(g, scene.strands[s].edges);
      return bishop_dofs_from_geometry(models.rods[s], r.vertices, r.directors);
    }
    return {};
  };

  // A stage's verdict reads the stage's geometry, clamps and overlaps, and the next stage needs only
  // that geometry: with more than one thread each verdict runs on a thread of its own (beyond those
  // of the solves) beside the later stages' solves. It is a function of its inputs alone, so the
  // result is the same bit for bit; the stages are recorded in order either way, once their verdicts
  // are in. Not with a stage cache: what it keeps, and so what a later run reuses, depends on the
  // order of its stores and lookups, which must stay that of one thread.
  const bool overlap_verdicts = thread_count(opt.threads) > 1 && !opt.cache;
  // The stages waiting for their verdicts, in order; after everything the verdicts read, so that an
  // exception waits for them first.
  std::vector<PendingStage> pending;
  const auto record = [&](PendingStage& p) {
    const StageAssessment a = p.assessment.get();
    StageResult& stage = p.stage;
    stage.status = stage_status(p.worst, a.verdict);
    if (p.carried_only && a.verdict.converged()) stage.status = StageStatus::Converged;
    stage.energy = a.total;
    stage.max_violation = a.max_violation;
    stage.kkt_residual = a.verdict.kkt_residual;
    stage.stationarity = a.verdict.stationarity.measure;
    stage.stationarity_floor = a.verdict.stationarity.floor;
    stage.stable = a.verdict.second_order == Verdict::SecondOrder::Minimum;
    for (size_t s = 0; s < ns; ++s) {
      const auto& spec = scene.strands[s];
      const StrandGeometry& g = p.geometry[s];
      stage.strands.push_back({spec.id, g.rest_edge_length, g.stiffness, g.vertices, g.directors, a.energies[s]});
    }
    for (const auto& o : p.overlaps) {
      OverlapResult r{scene.strands[o.top].id, scene.strands[o.bottom].id, o.top_vertex, o.bottom_vertex, o.offset};
      r.point = o.point;
      if (o.point == CrossingPoint::Interpolated) {
        r.top_arc_length = o.top_sigma * scene.strands[o.top].length / scene.strands[o.top].edges;
        r.bottom_arc_length = o.bottom_sigma * scene.strands[o.bottom].length / scene.strands[o.bottom].edges;
      }
      stage.overlaps.push_back(r);
    }
    // Only a stage this run solved whole from its usual start stands for the stage's inputs.
    if (p.store) opt.cache->store_stage(p.key, stage, opt.run_label);
    result.stages.push_back(std::move(stage));
  };
  const auto record_pending = [&] {
    for (PendingStage& p : pending) record(p);
    pending.clear();
  };

  for (StageKind kind : {StageKind::Elastica, StageKind::Twisted, StageKind::Interlaced}) {
    if (static_cast<int>(kind) > static_cast<int>(opt.last_stage)) break;
    StageResult stage;
    stage.kind = kind;
    std::vector<SceneOverlap> overlaps;
    std::vector<std::vector<int>> groups;
    if (kind == StageKind::Interlaced) {
      overlaps = select_overlaps(scene, models, q_prev);
      groups = overlap_components(ns, overlaps);
    } else {
      for (size_t s = 0; s < ns; ++s) groups.push_back({static_cast<int>(s)});
    }
    // The stage's own clamps: stage I from the scene, later stages from stage I's shape.
    const auto& fixed_src = q_fixed;
    // Every group's inputs: clamps, overlaps, the usual start and the warm start (empty: none).
    std::vector<GroupInputs> inputs;
    for (const auto& grp : groups) {
      GroupInputs in;
      bool warm_given = false;
      for (int s : grp) {
        in.fixed.push_back(fixed_src[s]);
        const BishopRod& rod = models.rods[s];
        in.start.push_back(kind == StageKind::Twisted ? twisted_start(scene.strands[s], rod, q_prev[s]) : q_prev[s]);
        perturb_start(kind, rod, in.start.back(), opt.start_perturbation, opt.perturbation_seed, s);
        auto warm_q = warm(kind, static_cast<size_t>(s));
        if (!warm_q.empty()) {
          perturb_start(kind, rod, warm_q, opt.start_perturbation, opt.perturbation_seed, s);
          warm_given = true;
        }
        in.warm.push_back(std::move(warm_q));
      }
      if (warm_given)  // a strand of the group without a warm shape keeps its usual start
        for (size_t r = 0; r < grp.size(); ++r)
          if (in.warm[r].empty()) in.warm[r] = in.start[r];
      if (!warm_given) in.warm.clear();
      for (const auto& o : overlaps)
        if (std::find(grp.begin(), grp.end(), o.top) != grp.end()) in.overlaps.push_back(o);
      if (opt.cache) {
        in.usual_key = subproblem_digest(kind, scene, grp, in, in.start, solver_name, opt);
        if (!in.warm.empty()) in.warm_key = subproblem_digest(kind, scene, grp, in, in.warm, solver_name, opt);
      }
      inputs.push_back(std::move(in));
    }
    std::vector<bool> in_group(ns, false);
    for (const auto& g : groups)
      for (int s : g) in_group[s] = true;

    // The whole stage, solved before from its usual start with the same inputs: taken as it was.
    StageDigest stage_key;
    if (opt.cache) {
      stage_key = stage_digest(kind, scene, inputs, in_group, q_prev, overlaps, solver_name, opt);
      if (const StageCache::StageEntry* e = opt.cache->find_stage(stage_key)) {
        StageResult reused = e->result;
        reused.reused_from = e->origin;
        if (opt.log) opt.log(std::string(to_string(kind)) + ": reused from " + e->origin);
        std::vector<StrandGeometry> geometry;
        for (const auto& st : reused.strands) geometry.push_back({st.vertices, st.directors, st.rest_edge_length, st.stiffness});
        record_pending();
        result.stages.push_back(std::move(reused));
        q_prev = dofs_from_geometry(models, geometry);
        if (kind == StageKind::Elastica) q_fixed = q_prev;
        continue;
      }
    }

    // Start energies and violations of every group, for stage-level histories.
    std::vector<StageProblem> problems;
    std::vector<std::unique_ptr<PlanarElasticaProblem>> planar;  // stage I as the planar elastica
    std::vector<const SubproblemSolution*> cached;              // null: to be solved
    std::vector<double> e_now, v_now;
    for (size_t g = 0; g < groups.size(); ++g) {
      const auto& grp = groups[g];
      const GroupInputs& in = inputs[g];
      const SubproblemSolution* hit = nullptr;
      if (opt.cache && opt.reuse_subproblems) {
        hit = opt.cache->find_subproblem(in.usual_key);
        if (!hit && !in.warm.empty()) hit = opt.cache->find_subproblem(in.warm_key);
      }
      cached.push_back(hit);
      const auto& st = in.warm.empty() ? in.start : in.warm;
      problems.push_back(make_stage(kind, scene, models, grp, in.fixed, st, in.overlaps, opt.overlap));
      // The planar elastica has vertex unknowns: where edge-vector unknowns were asked for (long
      // strands, whose vertex form cannot be factorised in double precision) the full stage is solved.
      planar.push_back(!hit && uses_planar_elastica(kind, opt)
                           ? std::make_unique<PlanarElasticaProblem>(scene.strands[grp[0]], models.rods[grp[0]], st[0])
                           : nullptr);
      std::vector<double> x0(problems.back().num_variables());
      problems.back().start_point(x0);
      e_now.push_back(problems.back().energy(x0));
      v_now.push_back(point_violation(problems.back(), x0));
    }
    double carried_energy = 0.0;  // strands outside every group (stage III only)
    for (size_t s = 0; s < ns; ++s)
      if (!in_group[s]) {
        const BishopRod& rod = models.rods[s];
        RodState st;
        evaluate_state(rod, q_prev[s], st);
        carried_energy += energy(rod, st).total();
      }

    Stopwatch clock;
    // The subproblems are independent (one strand, or one connected group of strands): solved on
    // opt.threads threads, then recorded in order, so the stage is the same whatever the threads.
    std::vector<SubSolve> subs(groups.size());
    run_jobs(groups.size(), opt.threads, [&](size_t g) {
      if (cached[g]) return;  // taken from the stage cache
      SolverOptions so = opt.solver;
      so.time_limit_s = std::max(0.0, opt.solver.time_limit_s - clock.seconds());
      so.threads = groups.size() == 1 ? static_cast<int>(thread_count(opt.threads)) : 1;
      subs[g] = solve_subproblem(problems[g], opt.frame, planar[g].get(), solve, so);
    });
    std::vector<std::vector<double>> q_next = q_prev;
    std::vector<std::string> messages;
    SolverExit worst = SolverExit::Success;
    bool solved_all_from_usual_start = true;
    double time_offset = 0.0;
    for (size_t g = 0; g < groups.size(); ++g) {
      std::string who;
      for (int s : groups[g]) who += (who.empty() ? "" : "+") + scene.strands[s].id;
      SubproblemSolution solution;
      if (cached[g]) {
        solution = *cached[g];
        ++stage.reused_subproblems;
        solved_all_from_usual_start = false;
        if (opt.log) opt.log(std::string(to_string(kind)) + " strand " + who + ": reused");
      } else {
        const SubSolve& sub = subs[g];
        double e_others = carried_energy, v_others = 0.0;
        for (size_t h = 0; h < groups.size(); ++h)
          if (h != g) e_others += e_now[h], v_others = std::max(v_others, v_now[h]);
        add_subsolve(stage, sub, e_others, v_others, time_offset);
        time_offset += sub.seconds;
        const auto q = problems[g].full_point(sub.x);
        for (size_t r = 0; r < groups[g].size(); ++r) {
          const int off = problems[g].system().offset[r];
          solution.dofs.emplace_back(q.begin() + off, q.begin() + off + problems[g].system().rods[r].num_dofs());
        }
        solution.exit = sub.report.exit;
        solution.message = sub.report.message;
        const bool from_warm = !inputs[g].warm.empty();
        solved_all_from_usual_start = solved_all_from_usual_start && !from_warm;
        if (opt.cache && opt.reuse_subproblems)
          opt.cache->store_subproblem(from_warm ? inputs[g].warm_key : inputs[g].usual_key, solution);
        if (opt.log) opt.log(std::string(to_string(kind)) + " strand " + who + ": " + to_string(sub.report.exit));
      }
      for (size_t r = 0; r < groups[g].size(); ++r) q_next[groups[g][r]] = solution.dofs[r];
      const auto x = problems[g].reduced_point(flatten(solution.dofs));
      e_now[g] = problems[g].energy(x);
      v_now[g] = point_violation(problems[g], x);
      if (solution.exit != SolverExit::Success && worst == SolverExit::Success) worst = solution.exit;
      messages.push_back("strand " + who + ": " + solution.message);
    }
    stage.wall_time_s = clock.seconds();
    stage.subproblems = static_cast<int>(groups.size());
    stage.solver_exit = worst;
    // One message when every subproblem said the same, else each with its strands.
    std::string first = messages.empty() ? "" : messages[0].substr(messages[0].find(": ") + 2);
    bool same = std::all_of(messages.begin(), messages.end(),
                            [&](const std::string& m) { return m.substr(m.find(": ") + 2) == first; });
    if (same) stage.solver_message = first;
    else
      for (const auto& m : messages) stage.solver_message += (stage.solver_message.empty() ? "" : "; ") + m;
    if (groups.empty()) stage.solver_message = "no overlaps: every strand carried from the previous stage";

    // The verdict, from the geometry alone (exactly what `iss check` recomputes).
    std::vector<StrandGeometry> geometry;
    for (size_t s = 0; s < ns; ++s) {
      const BishopRod& rod = models.rods[s];
      RodState st;
      evaluate_state(rod, q_next[s], st);
      geometry.push_back(strand_geometry(rod, st));
    }
    PendingStage& p = pending.emplace_back();
    p.stage = std::move(stage);
    p.worst = worst;
    p.carried_only = groups.empty();
    p.store = opt.cache && solved_all_from_usual_start;
    p.key = stage_key;
    p.geometry = geometry;
    p.overlaps = overlaps;
    // Everything by value but the scene and its models, which outlive `pending`: q_fixed (fixed_src)
    // is reassigned below, while stage I's verdict may still be running.
    auto verdict = [&scene, &models, kind, fixed = fixed_src, geometry, overlaps, form = opt.overlap,
                    tol = opt.verdict] { return assess_stage(kind, scene, models, fixed, geometry, overlaps, form, tol); };
    bool deferred = !overlap_verdicts;
    if (!deferred) {
      try {
        p.assessment = std::async(std::launch::async, verdict);
      } catch (const std::system_error&) {  // no thread to be had: the verdict runs here instead
        deferred = true;
      }
    }
    if (deferred) {
      p.assessment = std::async(std::launch::deferred, std::move(verdict));
      record_pending();
    }
    // The next stage starts from the geometry-recovered point: the same numbers `iss check` sees.
    q_prev = dofs_from_geometry(models, geometry);
    if (kind == StageKind::Elastica) q_fixed = q_prev;
  }
  record_pending();
  return result;
}

PipelineResult run_nested_pipeline(const Scene& scene, const std::string& solver_name, const SolveFunction& solve,
                                   const PipelineOptions& options, int coarsest_edges) {
  int fewest = std::numeric_limits<int>::max();
  for (const auto& s : scene.strands) fewest = std::min(fewest, s.edges);
  const std::vector<int> levels = nested_levels(fewest, coarsest_edges);
  PipelineResult previous, result;
  std::vector<StageResult> spent;  // the coarser levels' costs, added to the finest's
  for (size_t l = 0; l < levels.size(); ++l) {
    // Level l has every strand's edges halved (rounded up) as often as the fewest's.
    const int halvings = static_cast<int>(levels.size() - 1 - l);
    Scene level = scene;
    for (auto& s : level.strands)
      for (int h = 0; h < halvings; ++h) s.edges = (s.edges + 1) / 2;
    PipelineOptions o = options;
    if (l > 0) o.start = &previous;
    result = run_pipeline(level, solver_name, solve, o);
    if (l + 1 < levels.size()) {
      for (size_t k = 0; k < result.stages.size(); ++k) {
        if (spent.size() <= k) spent.emplace_back();
        const StageResult& st = result.stages[k];
        spent[k].iterations += st.iterations;
        spent[k].edge_iterations += st.edge_iterations;
        spent[k].wall_time_s += st.wall_time_s;
        spent[k].evaluations.energy += st.evaluations.energy, spent[k].evaluations.gradient += st.evaluations.gradient;
        spent[k].evaluations.constraints += st.evaluations.constraints;
        spent[k].evaluations.jacobian += st.evaluations.jacobian, spent[k].evaluations.hessian += st.evaluations.hessian;
      }
      previous = std::move(result);
    }
  }
  for (size_t k = 0; k < result.stages.size() && k < spent.size(); ++k) {
    StageResult& st = result.stages[k];
    st.iterations += spent[k].iterations;
    st.edge_iterations += spent[k].edge_iterations;
    st.wall_time_s += spent[k].wall_time_s;
    st.evaluations.energy += spent[k].evaluations.energy, st.evaluations.gradient += spent[k].evaluations.gradient;
    st.evaluations.constraints += spent[k].evaluations.constraints;
    st.evaluations.jacobian += spent[k].evaluations.jacobian, st.evaluations.hessian += spent[k].evaluations.hessian;
  }
  return result;
}

}  // namespace iss
