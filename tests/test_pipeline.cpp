// The three-stage pipeline end to end: statuses are verdicts, clamps and end directors are physical,
// results survive a round trip through the file and `iss check`.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>

#include "backends.hpp"
#include "case_study.hpp"
#include "iss/check.hpp"
#include "iss/solvers/registry.hpp"
#include "iss/output_file.hpp"
#include "iss/result_io.hpp"

using namespace iss;
using namespace iss::test;

namespace {

PipelineResult run(const Scene& sc, const std::string& solver, int max_iter, OverlapForm f = OverlapForm::Vector) {
  PipelineOptions po;
  po.solver.max_iterations = max_iter;
  po.solver.time_limit_s = 60;
  po.overlap = f;
  const auto* s = find_solver(solver);
  REQUIRE(s != nullptr);
  return run_pipeline(sc, solver, s->solve, po);
}

LoadedResult round_trip(const PipelineResult& r) {
  const auto path = (std::filesystem::temp_directory_path() / ("iss-test-" + r.solver + ".json")).string();
  write_output_file(path, result_to_json(r).dump());
  auto loaded = read_result_file(path);
  std::remove(path.c_str());
  return loaded;
}

// Stage II/III properties that hold whether or not the stage converged.
void check_clamps_and_end_directors(const Scene& sc, const StageResult& first, const StageResult& st) {
  for (size_t s = 0; s < sc.strands.size(); ++s) {
    const auto& spec = sc.strands[s];
    const int n = spec.edges;
    const auto& v = st.strands[s].vertices;
    for (int i : {0, 1, n - 1, n}) CHECK(v[i] == first.strands[s].vertices[i]);  // eliminated: bit for bit
    const Vec3 t0 = (v[1] - v[0]).normalized(), tn = (v[n] - v[n - 1]).normalized();
    const Vec3 d0 = target_director(spec, t0, spec.twist_start_deg), dn = target_director(spec, tn, spec.twist_end_deg);
    // The physical directors, not angles: m1 of the end edges against n0 turned about the edge.
    CHECK(std::abs(signed_angle(d0, st.strands[s].directors[0], t0)) <= 1e-12);
    const double end_error = std::abs(signed_angle(dn, st.strands[s].directors[n - 1], tn));
    CHECK(end_error <= st.max_violation * 1.000001 + 1e-12);
    // The 45 degrees are really there: the end director is 45 degrees from the untwisted n0.
    const double twist = signed_angle(target_director(spec, tn, 0.0), st.strands[s].directors[n - 1], tn);
    CHECK(std::abs(twist - spec.twist_end_deg * std::numbers::pi / 180) <= st.max_violation * 1.000001 + 1e-12);
    // Edge lengths within the reported violation, and within the feasibility tolerance when converged.
    double worst = 0;
    for (int j = 1; j < n - 1; ++j) worst = std::max(worst, std::abs((v[j + 1] - v[j]).norm() - st.strands[s].rest_edge_length));
    CHECK(worst <= st.max_violation * 1.000001 + 1e-15);
    if (st.status == StageStatus::Converged) CHECK(worst <= 1e-9);
  }
}

}  // namespace

TEST_CASE("ipopt-lbfgs pipeline on variant 1: every status is the verdict of its own point", "[pipeline]" ISS_NEEDS_IPOPT) {
  const Scene sc = case_study_scene();
  const auto r = run(sc, "ipopt-lbfgs", 150);
  REQUIRE(r.stages.size() == 3);
  const auto loaded = round_trip(r);
  const auto rep = check_result(sc, loaded);
  for (const auto& m : rep.mismatches) UNSCOPED_INFO(m);
  CHECK(rep.ok());
  for (const auto& st : r.stages) {
    INFO(to_string(st.kind) << " " << to_string(st.status) << " " << st.solver_message);
    CHECK(std::isfinite(st.energy.total()));
    CHECK(!st.history.empty());
    CHECK(st.iterations > 0);
    CHECK(st.evaluations.gradient > 0);
  }
  CHECK(r.stages[2].overlaps.size() == 2);
  check_clamps_and_end_directors(sc, r.stages[0], r.stages[1]);
  check_clamps_and_end_directors(sc, r.stages[0], r.stages[2]);
}

TEST_CASE("a run stopped early is not converged, and says why", "[pipeline][verdict]" ISS_NEEDS_IPOPT) {
  const Scene sc = case_study_scene();
  const auto r = run(sc, "ipopt-lbfgs", 3);
  for (const auto& st : r.stages) {
    INFO(to_string(st.kind));
    CHECK(st.status == StageStatus::MaxIterations);
  }
}

TEST_CASE("stage III with the paper's overlap pair runs and reports its verdict", "[pipeline]" ISS_NEEDS_IPOPT) {
  const Scene sc = case_study_scene();
  const auto r = run(sc, "ipopt-lbfgs", 100, OverlapForm::Paper);
  REQUIRE(r.stages.size() == 3);
  const auto loaded = round_trip(r);
  CHECK(loaded.overlap == OverlapForm::Paper);
  CHECK(check_result(sc, loaded).ok());
  // Each overlap pair is two rows: 2 crossings' worth of overlaps, 4 rows, all in the verdict.
  CHECK(r.stages[2].overlaps.size() == 2);
}

TEST_CASE("iss check catches a tampered energy, a moved vertex and a false status", "[pipeline][check]" ISS_NEEDS_IPOPT) {
  const Scene sc = case_study_scene();
  const auto r = run(sc, "ipopt-lbfgs", 40);
  auto good = round_trip(r);
  REQUIRE(check_result(sc, good).ok());
  auto e = good;
  e.stages[1].energy.bending *= 1 + 1e-6;
  CHECK_FALSE(check_result(sc, e).ok());
  auto v = good;
  v.stages[2].geometry[0].vertices[7].z() += 1e-4;
  CHECK_FALSE(check_result(sc, v).ok());
  auto s = good;
  s.stages[0].status = s.stages[0].status == StageStatus::Converged ? StageStatus::Failed : StageStatus::Converged;
  CHECK_FALSE(check_result(sc, s).ok());
  auto c = good;  // a clamp moved in stage II
  c.stages[1].geometry[1].vertices[1].x() += 1e-6;
  CHECK_FALSE(check_result(sc, c).ok());
}

TEST_CASE("a result file with an unknown stage, status or overlap form is refused naming file and field",
          "[pipeline][check]") {
  const Scene sc = case_study_scene();
  PipelineOptions po;
  po.last_stage = StageKind::Elastica;
  po.frame = Frame::Reference;
  const auto r = run_pipeline(sc, "newton", find_solver("newton")->solve, po);
  const auto path = (std::filesystem::temp_directory_path() / "iss-test-words.json").string();
  for (const auto& [field, word] : std::vector<std::pair<std::string, std::string>>{
           {"stages[0].stage", "planar"}, {"stages[0].status", "almost"}, {"formulation.overlap", "woven"}}) {
    INFO(field);
    nlohmann::json j = result_to_json(r);
    if (field == "stages[0].stage") j["stages"][0]["stage"] = word;
    if (field == "stages[0].status") j["stages"][0]["status"] = word;
    if (field == "formulation.overlap") j["formulation"]["overlap"] = word;
    write_output_file(path, j.dump());
    CHECK_THROWS_WITH(read_result_file(path), Catch::StartsWith(path + ": " + field + ": unknown ") &&
                                                  Catch::Contains("'" + word + "' (expected \""));
  }
  std::remove(path.c_str());
}

TEST_CASE("stage I of the accurate back-ends equals the independent planar elastica to 1e-8", "[pipeline][exact]") {
  const Scene sc = case_study_scene();
  for (const std::string& solver : built({"newton", "ipopt-exact"})) {
    PipelineOptions po;
    po.last_stage = StageKind::Elastica;
    po.frame = Frame::Reference;
    const auto r = run_pipeline(sc, solver, find_solver(solver)->solve, po);
    REQUIRE(r.stages.size() == 1);
    CHECK(r.stages[0].status == StageStatus::Converged);
    for (size_t s = 0; s < 3; ++s) {
      const auto& spec = sc.strands[s];
      const auto ref = planar_elastica(spec.edges, rectangular_section(spec.material).B2, spec.length, spec.span());
      INFO(solver << " strand " << spec.id);
      CHECK(std::abs(r.stages[0].strands[s].energy.total() - ref.energy) <= 1e-8 * ref.energy);
    }
  }
}

TEST_CASE("stage I energies of the pipeline converge to the continuum elastica at second order", "[pipeline][exact]" ISS_NEEDS_IPOPT) {
  // The solved discrete elastica (not the planar reference) at 20, 40, 80, 160 edges: the error
  // against GSL's elliptic-integral value falls by 4 +- 0.3 per doubling. The verdict's relative KKT
  // residual has a rounding floor of about eps * (B1 / e-bar^3) * |x| / |g|, which grows like n^3 and
  // is highest for the strand with the smallest forces (measured with ipopt-exact: strand 2 reaches
  // 3e-10, 5e-9, 4e-8, 5e-7 at 20 ... 160 edges; strand 1 stays below 1e-9): above 40 edges strands 2
  // and 3 cannot be certified at 1e-8 in double precision, so the status is required only up to 40;
  // feasibility always.
  for (size_t s = 0; s < 3; ++s) {
    double prev = 0;
    for (int n : {20, 40, 80, 160}) {
      const Scene sc = case_study_scene("1>2>3", Vec3(0.10, 0.05, 2.00), n);
      const auto& spec = sc.strands[s];
      Scene one = sc;
      one.strands = {spec};
      one.crossings.clear();
      PipelineOptions po;
      po.last_stage = StageKind::Elastica;
      po.frame = Frame::Reference;
      const auto r = run_pipeline(one, "ipopt-exact", find_solver("ipopt-exact")->solve, po);
      const auto& st = r.stages[0];
      const double err = st.energy.total() - continuum_elastica_energy(rectangular_section(spec.material).B2, spec.length, spec.span());
      INFO("strand " << spec.id << " edges " << n << " error " << err << " status " << to_string(st.status) << " kkt " << st.kkt_residual);
      if (n <= 40) CHECK(st.status == StageStatus::Converged);
      CHECK(st.max_violation <= 1e-10);
      CHECK(st.kkt_residual <= 1e-6);
      CHECK(err > 0);
      if (prev != 0) CHECK(prev / err == Approx(4.0).margin(0.3));
      prev = err;
    }
  }
}

TEST_CASE("newton and ipopt-exact converge on every stage of variant 1 in both parametrisations of the overlaps",
          "[pipeline]") {
  const Scene sc = case_study_scene();
  for (const std::string& solver : built({"newton", "ipopt-exact"})) {
    PipelineOptions po;
    po.frame = Frame::Reference;
    const auto r = run_pipeline(sc, solver, find_solver(solver)->solve, po);
    for (const auto& st : r.stages) {
      INFO(solver << " " << to_string(st.kind) << ": " << st.solver_message);
      CHECK(st.status == StageStatus::Converged);
      CHECK(st.max_violation <= 1e-10);
      CHECK(st.stationarity <= VerdictTolerances{}.stationarity);
    }
    check_clamps_and_end_directors(sc, r.stages[0], r.stages[1]);
    check_clamps_and_end_directors(sc, r.stages[0], r.stages[2]);
    CHECK(check_result(sc, round_trip(r)).ok());
  }
}
