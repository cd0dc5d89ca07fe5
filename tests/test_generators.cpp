// The weave generators (docs/weaves.md): valid scenes, orders that alternate along every strand,
// refused parameters, and small weaves that newton solves in all three stages.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>

#include "case_study.hpp"
#include "cli.hpp"
#include "iss/generators.hpp"
#include "iss/pipeline.hpp"
#include "iss/solvers/registry.hpp"
#include "iss/stage_cache.hpp"

using namespace iss;

namespace {

// Along every strand, its crossings sorted by their distance from its start must put it over, then
// under, then over ... (or the reverse): the weave alternates.
void require_alternating(const Scene& sc) {
  std::map<std::string, std::vector<std::pair<double, bool>>> along;  // id -> (distance, on top)
  for (const auto& c : sc.crossings) {
    REQUIRE(c.order.size() == 2);
    for (size_t k = 0; k < 2; ++k) {
      const auto& s = sc.strands[sc.strand_index(c.order[k])];
      const Vec3 plan(c.handle.x(), c.handle.y(), 0.0);
      along[s.id].emplace_back((plan - s.start).norm(), k == 0);
    }
  }
  for (auto& [id, xs] : along) {
    std::sort(xs.begin(), xs.end());
    for (size_t k = 1; k < xs.size(); ++k) {
      INFO("strand " << id << ", crossings " << k - 1 << " and " << k);
      CHECK(xs[k].second != xs[k - 1].second);
    }
  }
}

}  // namespace

TEST_CASE("a plain weave has rows x cols crossings, alternating along every strand", "[generators]") {
  WeaveOptions o;
  o.rows = 3, o.cols = 4;
  const Scene sc = generate_weave(WeaveKind::Plain, o);
  CHECK(sc.strands.size() == 7);
  CHECK(sc.crossings.size() == 12);
  for (const auto& s : sc.strands) CHECK(s.length == Approx(o.length_ratio * s.span()).epsilon(1e-14));
  require_alternating(sc);
}

TEST_CASE("a triaxial weave has three families, no triple points, alternating along every strand", "[generators]") {
  for (int n : {1, 2, 3, 4}) {
    INFO(n << " strands a family");
    WeaveOptions o;
    o.rows = n;
    const Scene sc = generate_weave(WeaveKind::Triaxial, o);  // throws on three strands through one point
    CHECK(sc.strands.size() == static_cast<size_t>(3 * n));
    // Each pair of families crosses at most n^2 times.
    CHECK(sc.crossings.size() >= static_cast<size_t>(n * n));
    CHECK(sc.crossings.size() <= static_cast<size_t>(3 * n * n));
    require_alternating(sc);
  }
}

TEST_CASE("a generated scene is written and read back unchanged", "[generators]") {
  WeaveOptions o;
  o.rows = 2, o.cols = 3, o.twist_deg = 30, o.material.width = 0.1, o.material.thickness = 0.004;
  const Scene sc = generate_weave(WeaveKind::Plain, o);
  const Scene back = parse_scene(scene_to_json(sc), "round-trip");
  REQUIRE(back.strands.size() == sc.strands.size());
  REQUIRE(back.crossings.size() == sc.crossings.size());
  for (size_t s = 0; s < sc.strands.size(); ++s) {
    CHECK(back.strands[s].id == sc.strands[s].id);
    CHECK(back.strands[s].start == sc.strands[s].start);
    CHECK(back.strands[s].end == sc.strands[s].end);
    CHECK(back.strands[s].length == sc.strands[s].length);
    CHECK(back.strands[s].edges == sc.strands[s].edges);
    CHECK(back.strands[s].twist_end_deg == 30);
    CHECK(back.strands[s].material.thickness == 0.004);
  }
  for (size_t c = 0; c < sc.crossings.size(); ++c) {
    CHECK(back.crossings[c].handle == sc.crossings[c].handle);
    CHECK(back.crossings[c].order == sc.crossings[c].order);
    CHECK(back.crossings[c].offset == 0.004);  // the thickness: the strips touch
  }
}

TEST_CASE("bad weave parameters are refused with the option named", "[generators]") {
  const auto refused = [](WeaveKind kind, auto change, const std::string& option) {
    WeaveOptions o;
    change(o);
    INFO(option);
    CHECK(o.invalid_reason(kind).rfind(option + ":", 0) == 0);
    CHECK_THROWS_AS(generate_weave(kind, o), std::invalid_argument);
  };
  refused(WeaveKind::Plain, [](WeaveOptions& o) { o.rows = 0; }, "--rows");
  refused(WeaveKind::Plain, [](WeaveOptions& o) { o.cols = -2; }, "--cols");
  refused(WeaveKind::Triaxial, [](WeaveOptions& o) { o.rows = 0; }, "--strands");
  refused(WeaveKind::Plain, [](WeaveOptions& o) { o.spacing = 0; }, "--spacing");
  refused(WeaveKind::Plain, [](WeaveOptions& o) { o.length_ratio = 1.0; }, "--length-ratio");
  refused(WeaveKind::Plain, [](WeaveOptions& o) { o.length_ratio = std::nan(""); }, "--length-ratio");
  refused(WeaveKind::Plain, [](WeaveOptions& o) { o.material.width = 0.6; }, "--section");
  refused(WeaveKind::Plain, [](WeaveOptions& o) { o.material.thickness = 0.2; }, "--section");
  refused(WeaveKind::Plain, [](WeaveOptions& o) { o.twist_deg = 400; }, "--twist");
  refused(WeaveKind::Plain, [](WeaveOptions& o) { o.edges = 3; }, "--edges");
  refused(WeaveKind::Plain, [](WeaveOptions& o) { o.edges = 8; }, "--edges");  // edges longer than a third of the spacing
  refused(WeaveKind::Plain, [](WeaveOptions& o) { o.offset = -1; }, "--offset");
}

TEST_CASE("iss generate writes a scene, or exits 2 naming the bad option", "[generators][cli]") {
  const auto dir = std::filesystem::temp_directory_path() / "iss-test-generate";
  std::filesystem::create_directories(dir);
  const std::string out = (dir / "w.json").string();
  std::filesystem::remove(out);
  const std::string iss = test::quoted(test::iss_binary());
  const std::string err = (dir / "err.txt").string();
  int rc = std::system((iss + " generate plain-weave --rows 0 --out " + test::quoted(out) + " 2>" + test::quoted(err)).c_str());
  CHECK(WEXITSTATUS(rc) == 2);
  CHECK(test::slurp(err).find("--rows") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(out));
  rc = std::system((iss + " generate triaxial --strands 2 --section 0.1,0.004 --out " + test::quoted(out) + " >/dev/null").c_str());
  REQUIRE(WEXITSTATUS(rc) == 0);
  const Scene sc = read_scene_file(out);
  CHECK(sc.strands.size() == 6);
  CHECK(sc.strands[0].material.width == 0.1);
}

TEST_CASE("small generated weaves converge in all three stages with newton", "[generators][solve]") {
  const auto* newton = find_solver("newton");
  REQUIRE(newton != nullptr);
  for (WeaveKind kind : {WeaveKind::Plain, WeaveKind::Triaxial}) {
    WeaveOptions o;
    o.rows = 2, o.cols = 2;
    if (kind == WeaveKind::Triaxial) o.rows = 1;
    const Scene sc = generate_weave(kind, o);
    INFO(sc.name << ", " << sc.strands.size() << " strands, " << sc.crossings.size() << " crossings");
    PipelineOptions po;
    po.frame = auto_frame(true, sc);
    po.solver.max_iterations = 500;
    const auto r = run_pipeline(sc, "newton", newton->solve, po);
    REQUIRE(r.stages.size() == 3);
    for (const auto& st : r.stages) {
      INFO(to_string(st.kind) << ": " << to_string(st.status) << ", " << st.solver_message);
      CHECK(st.status == StageStatus::Converged);
    }
    CHECK(r.stages[2].subproblems == 1);  // every strand crosses another: one connected weave
  }
}

TEST_CASE("a weave's stage III reaches the same equilibrium with either KKT factorisation", "[generators][solve][kkt]") {
  // The two factorisations differ in rounding only (tests/test_kkt_system.cpp), so newton's iterates
  // drift apart by rounding and both must end converged at one energy, to the verdict's accuracy.
  const auto* newton = find_solver("newton");
  WeaveOptions o;
  o.rows = 4, o.cols = 4;
  const Scene sc = generate_weave(WeaveKind::Plain, o);
  std::vector<double> energy;
  for (const char* form : {"simplicial", "supernodal"}) {
    PipelineOptions po;
    po.frame = auto_frame(true, sc);
    po.solver.max_iterations = 500;
    po.solver.extra["newton_factorisation"] = form;
    const auto r = run_pipeline(sc, "newton", newton->solve, po);
    REQUIRE(r.stages.size() == 3);
    const auto& st = r.stages[2];
    INFO(form << ": " << to_string(st.status) << ", " << st.solver_message.substr(0, 300));
    REQUIRE(st.status == StageStatus::Converged);
    CHECK((st.solver_message.find("supernodal factorisations") != std::string::npos) == (std::string(form) == "supernodal"));
    energy.push_back(st.energy.total());
  }
  CHECK(std::abs(energy[1] - energy[0]) <= 1e-8 * std::abs(energy[0]));
}

namespace {

// The stages of two runs are the same bit for bit: what the verdict recorded, the histories and the
// strands' shapes and energies.
void check_same_stages(const PipelineResult& serial, const PipelineResult& parallel) {
  REQUIRE(serial.stages.size() == parallel.stages.size());
  for (size_t k = 0; k < serial.stages.size(); ++k) {
    const auto &a = serial.stages[k], &b = parallel.stages[k];
    INFO(to_string(a.kind));
    CHECK(a.kind == b.kind);
    CHECK(a.status == StageStatus::Converged);
    CHECK(a.status == b.status);
    CHECK(a.iterations == b.iterations);
    CHECK(a.evaluations.total() == b.evaluations.total());
    CHECK(a.energy.bending == b.energy.bending);
    CHECK(a.energy.twisting == b.energy.twisting);
    // On several threads the verdicts ran beside the later stages' solves, on one after each.
    CHECK(a.stationarity == b.stationarity);
    CHECK((a.stationarity_floor == b.stationarity_floor ||
           (std::isnan(a.stationarity_floor) && std::isnan(b.stationarity_floor))));
    CHECK(a.kkt_residual == b.kkt_residual);
    CHECK(a.max_violation == b.max_violation);
    CHECK(a.stable == b.stable);
    CHECK(a.solver_message.size() > 0);
    REQUIRE(a.history.size() == b.history.size());
    for (size_t h = 0; h < a.history.size(); ++h) {
      CHECK(a.history[h].iteration == b.history[h].iteration);
      CHECK(a.history[h].energy == b.history[h].energy);
      CHECK(a.history[h].max_violation == b.history[h].max_violation);
      CHECK(a.history[h].evaluations == b.history[h].evaluations);
    }
    REQUIRE(a.strands.size() == b.strands.size());
    CHECK(a.overlaps.size() == b.overlaps.size());
    for (size_t s = 0; s < a.strands.size(); ++s) {
      CHECK(a.strands[s].energy.bending == b.strands[s].energy.bending);
      CHECK(a.strands[s].energy.twisting == b.strands[s].energy.twisting);
      CHECK(a.strands[s].vertices == b.strands[s].vertices);
      CHECK(a.strands[s].directors == b.strands[s].directors);
    }
  }
}

}  // namespace

TEST_CASE("a stage solved on several threads is the same bit for bit as on one", "[generators][threads]") {
  // Two weaves side by side: stage III has two connected groups, stages I and II eight strands.
  WeaveOptions o;
  o.rows = 2, o.cols = 2;
  Scene sc = generate_weave(WeaveKind::Plain, o);
  o.rows = 1;
  Scene other = generate_weave(WeaveKind::Triaxial, o);
  const Vec3 shift(5.0, 0.0, 0.0);
  for (auto s : other.strands) {
    s.id = "t" + s.id, s.start += shift, s.end += shift;
    sc.strands.push_back(s);
  }
  for (auto c : other.crossings) {
    c.handle += shift;
    for (auto& id : c.order) id = "t" + id;
    sc.crossings.push_back(c);
  }
  const auto* newton = find_solver("newton");
  REQUIRE(newton->reentrant);
  PipelineOptions po;
  po.frame = auto_frame(true, sc);
  const auto serial = run_pipeline(sc, "newton", newton->solve, po);
  po.threads = 3;
  const auto parallel = run_pipeline(sc, "newton", newton->solve, po);
  REQUIRE(serial.stages.size() == 3);
  REQUIRE(parallel.stages.size() == 3);
  CHECK(serial.stages[2].subproblems == 2);
  check_same_stages(serial, parallel);
}

TEST_CASE("a weave solved as one problem on several threads is the same bit for bit as on one", "[generators][threads]") {
  // One connected 4 x 4 weave: stage III is one problem, whose supernodal KKT factorisation newton
  // shares between the threads (KktSystem::set_threads).
  WeaveOptions o;
  o.rows = 4, o.cols = 4;
  const Scene sc = generate_weave(WeaveKind::Plain, o);
  const auto* newton = find_solver("newton");
  PipelineOptions po;
  po.frame = auto_frame(true, sc);
  const auto serial = run_pipeline(sc, "newton", newton->solve, po);
  po.threads = 2;
  const auto parallel = run_pipeline(sc, "newton", newton->solve, po);
  REQUIRE(serial.stages.size() == 3);
  CHECK(serial.stages[2].subproblems == 1);
  INFO(parallel.stages[2].solver_message.substr(0, 300));
  CHECK(parallel.stages[2].solver_message.find("supernodal factorisations (on 2 threads)") != std::string::npos);
  check_same_stages(serial, parallel);
}

TEST_CASE("on several threads, a pipeline stopped early, one that throws and one with a stage cache "
          "behave as on one", "[generators][threads]") {
  const auto* newton = find_solver("newton");
  const Scene case_study = iss::test::case_study_scene();
  PipelineOptions po;
  po.frame = auto_frame(true, case_study);
  po.threads = 3;
  SECTION("stopped after stage II: both stages recorded, in order, with their verdicts") {
    po.last_stage = StageKind::Twisted;
    const auto parallel = run_pipeline(case_study, "newton", newton->solve, po);
    po.threads = 1;
    const auto serial = run_pipeline(case_study, "newton", newton->solve, po);
    REQUIRE(parallel.stages.size() == 2);
    REQUIRE(serial.stages.size() == 2);
    for (size_t k = 0; k < 2; ++k) {
      CHECK(parallel.stages[k].kind == serial.stages[k].kind);
      CHECK(parallel.stages[k].status == StageStatus::Converged);
      CHECK(parallel.stages[k].stationarity == serial.stages[k].stationarity);
      CHECK(parallel.stages[k].energy.total() == serial.stages[k].energy.total());
    }
  }
  SECTION("a handle on a clamped vertex throws at stage III while stage II's verdict may still run") {
    // Strand 1 starts at (-1.95, 0, 0): its vertex nearest to this handle is its clamped vertex 0.
    const Scene sc = iss::test::case_study_scene("1>2>3", Vec3(-1.95, 0.0, 0.05));
    CHECK_THROWS_AS(run_pipeline(sc, "newton", newton->solve, po), SceneError);
  }
  SECTION("with a stage cache too small for the run, the same stages are reused as on one thread") {
    // Two entries a level: which stages the second run finds depends on the order of the first
    // run's stores and the second's lookups, the order one thread gives.
    std::vector<std::string> reused[2];
    std::vector<int> reused_subproblems[2];
    for (int k : {0, 1}) {
      StageCacheOptions small;
      small.max_entries = 2;
      StageCache cache(small);
      po.threads = k == 0 ? 1 : 3;
      po.cache = &cache;
      po.run_label = "first";
      REQUIRE(run_pipeline(case_study, "newton", newton->solve, po).all_converged());
      po.run_label = "again";
      const auto again = run_pipeline(case_study, "newton", newton->solve, po);
      REQUIRE(again.stages.size() == 3);
      for (const auto& st : again.stages) {
        reused[k].push_back(st.reused_from);
        reused_subproblems[k].push_back(st.reused_subproblems);
      }
    }
    // The cache is too small for every stage of the first run to be found whole again.
    CHECK(reused[0] != std::vector<std::string>{"first", "first", "first"});
    CHECK(reused[1] == reused[0]);
    CHECK(reused_subproblems[1] == reused_subproblems[0]);
  }
}
