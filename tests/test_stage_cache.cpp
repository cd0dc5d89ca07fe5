// The stage cache (stage_cache.hpp): a stage whose inputs are unchanged is taken from it bit for bit,
// a change of any ingredient of its key solves it again, and within a stage only the subproblems
// whose inputs changed are solved.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <unistd.h>

#include "case_study.hpp"
#include "iss/result_io.hpp"
#include "iss/solvers/registry.hpp"
#include "iss/stage_cache.hpp"
#include "study.hpp"

using namespace iss;
using namespace iss::test;
namespace fs = std::filesystem;

namespace {

// What `iss solve` hands newton: the reference frames, the verdict's feasibility.
PipelineOptions options(StageCache* cache, const std::string& label) {
  PipelineOptions po;
  po.frame = Frame::Reference;
  po.solver.max_iterations = 2000;
  po.solver.constraint_tolerance = po.verdict.feasibility;
  po.solver.time_limit_s = 30;
  po.cache = cache;
  po.run_label = label;
  return po;
}

PipelineResult solve(const Scene& sc, const PipelineOptions& po, const std::string& solver = "newton") {
  return run_pipeline(sc, solver, find_solver(solver)->solve, po);
}

// Every field of a stage, the timings and history included, compared exactly.
void require_same_stage(const StageResult& a, const StageResult& b) {
  CHECK(a.kind == b.kind);
  CHECK(a.status == b.status);
  CHECK(a.solver_message == b.solver_message);
  CHECK(a.iterations == b.iterations);
  CHECK(a.evaluations.total() == b.evaluations.total());
  CHECK(a.wall_time_s == b.wall_time_s);
  CHECK(a.energy.total() == b.energy.total());
  CHECK(a.max_violation == b.max_violation);
  CHECK(a.stationarity == b.stationarity);
  CHECK(a.history.size() == b.history.size());
  REQUIRE(a.strands.size() == b.strands.size());
  for (size_t s = 0; s < a.strands.size(); ++s) {
    CHECK(a.strands[s].vertices == b.strands[s].vertices);
    CHECK(a.strands[s].directors == b.strands[s].directors);
  }
}

bool same_shape(const StageResult& a, const StageResult& b) {
  for (size_t s = 0; s < a.strands.size(); ++s)
    if (a.strands[s].vertices != b.strands[s].vertices || a.strands[s].directors != b.strands[s].directors) return false;
  return true;
}

}  // namespace

TEST_CASE("stage cache: a hit returns the stage bit for bit, the same as solving it", "[stage-cache]") {
  const Scene sc = case_study_scene();
  StageCache cache;
  const PipelineResult first = solve(sc, options(&cache, "first"));
  REQUIRE(first.all_converged());
  for (const auto& st : first.stages) CHECK(st.reused_from.empty());
  const PipelineResult again = solve(sc, options(&cache, "again"));
  REQUIRE(again.stages.size() == 3);
  for (size_t k = 0; k < 3; ++k) {
    INFO("stage " << k + 1);
    CHECK(again.stages[k].reused_from == "first");
    require_same_stage(first.stages[k], again.stages[k]);
  }
  // The cache changes nothing of what is solved: the same shapes as a run without it.
  const PipelineResult plain = solve(sc, options(nullptr, ""));
  for (size_t k = 0; k < 3; ++k) CHECK(same_shape(plain.stages[k], first.stages[k]));
  CHECK(cache.counts().stage_hits == 3);
}

TEST_CASE("stage cache: a change of any ingredient of a stage's key solves it again", "[stage-cache]") {
  const Scene base = case_study_scene();
  StageCache cache;
  const PipelineResult reference = solve(base, options(&cache, "base"));
  REQUIRE(reference.all_converged());

  // Each change, and the first stage it must miss at (every later stage depends on that one).
  struct Change {
    std::string what;
    int first_missed;  // 1, 2 or 3
    std::function<void(Scene&, PipelineOptions&, std::string&)> apply;
  };
  const std::vector<Change> changes = {
      {"a strand's length", 1, [](Scene& s, PipelineOptions&, std::string&) { s.strands[2].length += 1e-3; }},
      {"a support", 1, [](Scene& s, PipelineOptions&, std::string&) { s.strands[0].start.x() -= 1e-3; }},
      {"Young's modulus", 1, [](Scene& s, PipelineOptions&, std::string&) { s.strands[1].material.youngs_modulus *= 1.01; }},
      {"the width", 1, [](Scene& s, PipelineOptions&, std::string&) { s.strands[1].material.width *= 1.01; }},
      {"the thickness", 1, [](Scene& s, PipelineOptions&, std::string&) { s.strands[1].material.thickness *= 1.01; }},
      {"Poisson's ratio", 1, [](Scene& s, PipelineOptions&, std::string&) { s.strands[1].material.poisson_ratio = 0.35; }},
      {"the edge count", 1, [](Scene& s, PipelineOptions&, std::string&) { s.strands[0].edges = 22; }},
      {"a strand's id", 1, [](Scene& s, PipelineOptions&, std::string&) {
         s.strands[0].id = "one";
         s.crossings[0].order[0] = "one";
       }},
      {"the back-end's tolerance", 1, [](Scene&, PipelineOptions& o, std::string&) { o.solver.tolerance = 1e-11; }},
      {"the back-end's iteration budget", 1, [](Scene&, PipelineOptions& o, std::string&) { o.solver.max_iterations = 199; }},
      {"a back-end option by name", 1, [](Scene&, PipelineOptions& o, std::string&) { o.solver.extra["x"] = "1"; }},
      {"the back-end", 1, [](Scene&, PipelineOptions&, std::string& solver) { solver = "newton-other"; }},
      {"the verdict's tolerance", 1, [](Scene&, PipelineOptions& o, std::string&) { o.verdict.stationarity = 1e-11; }},
      {"the start point", 1, [](Scene&, PipelineOptions& o, std::string&) { o.start_perturbation = 1e-3; }},
      {"the elastica's form", 1, [](Scene&, PipelineOptions& o, std::string&) { o.planar_elastica = false; }},
      {"an end twist", 2, [](Scene& s, PipelineOptions&, std::string&) { s.strands[1].twist_end_deg = 40; }},
      {"a start twist", 2, [](Scene& s, PipelineOptions&, std::string&) { s.strands[1].twist_start_deg = 5; }},
      {"the offset", 3, [](Scene& s, PipelineOptions&, std::string&) { s.crossings[0].offset = 0.21; }},
      {"the overlap order", 3, [](Scene& s, PipelineOptions&, std::string&) { s.crossings[0].order = {"2", "1", "3"}; }},
      {"the handle, to other vertices", 3,
       [](Scene& s, PipelineOptions&, std::string&) { s.crossings[0].handle = Vec3(0.45, 0.26, 2.0); }},
      {"the overlap equations", 3, [](Scene&, PipelineOptions& o, std::string&) { o.overlap = OverlapForm::Paper; }},
  };
  for (const auto& c : changes) {
    INFO("changed: " << c.what);
    Scene sc = base;
    PipelineOptions po = options(&cache, "changed");
    po.reuse_subproblems = false;  // whole stages only: a stage is either reused or solved here
    std::string solver = "newton";
    c.apply(sc, po, solver);
    const PipelineResult r = run_pipeline(sc, solver, find_solver("newton")->solve, po);
    REQUIRE(r.stages.size() == 3);
    for (int k = 1; k <= 3; ++k) {
      INFO("stage " << k);
      CHECK(r.stages[k - 1].reused_from == (k < c.first_missed ? "base" : ""));
    }
  }
  // A handle moved within the same nearest vertices poses the same problem: stage III is reused too.
  Scene near = base;
  near.crossings[0].handle += Vec3(1e-4, 0, 0);
  const PipelineResult r = solve(near, options(&cache, "near"));
  for (const auto& st : r.stages) CHECK(st.reused_from == "base");
}

TEST_CASE("stage cache: only the subproblems whose inputs changed are solved, to the shape solving all gives",
          "[stage-cache]") {
  const Scene base = case_study_scene();
  StageCache cache;
  REQUIRE(solve(base, options(&cache, "base")).all_converged());
  Scene longer = base;
  longer.strands[2].length += 0.01;
  const PipelineResult partial = solve(longer, options(&cache, "longer"));
  REQUIRE(partial.all_converged());
  // Stage I: strands 1 and 2 are the base's, strand 3 is solved; stage II alike (its inputs come from
  // stage I); stage III is one component of all three strands, solved.
  CHECK(partial.stages[0].reused_from.empty());
  CHECK(partial.stages[0].reused_subproblems == 2);
  CHECK(partial.stages[1].reused_subproblems == 2);
  CHECK(partial.stages[2].reused_subproblems == 0);
  CHECK(partial.stages[0].iterations > 0);
  const PipelineResult whole = solve(longer, options(nullptr, ""));
  for (size_t k = 0; k < 3; ++k) {
    INFO("stage " << k + 1);
    CHECK(same_shape(whole.stages[k], partial.stages[k]));
    CHECK(whole.stages[k].energy.total() == partial.stages[k].energy.total());
    CHECK(whole.stages[k].status == partial.stages[k].status);
  }
}

TEST_CASE("stage cache: a warm-started handle move solves stage III only, and never replaces the stages before it",
          "[stage-cache]") {
  const Scene base = case_study_scene();
  StageCache cache;
  const PipelineResult first = solve(base, options(&cache, "first"));
  REQUIRE(first.all_converged());
  Scene moved = base;
  moved.crossings[0].handle = Vec3(0.45, 0.26, 2.0);
  PipelineOptions po = options(&cache, "moved");
  po.start = &first;
  const PipelineResult r = solve(moved, po);
  CHECK(r.stages[0].reused_from == "first");
  CHECK(r.stages[1].reused_from == "first");
  CHECK(r.stages[2].reused_from.empty());
  CHECK(r.stages[2].iterations > 0);
  CHECK(r.stages[2].status == StageStatus::Converged);
  CHECK(r.stages[2].energy.total() != first.stages[2].energy.total());
  // Back to the first handle: its stage III, solved from its usual start, is taken as it was.
  PipelineOptions back = options(&cache, "back");
  back.start = &r;
  const PipelineResult b = solve(base, back);
  for (size_t k = 0; k < 3; ++k) require_same_stage(first.stages[k], b.stages[k]);
}

TEST_CASE("stage cache: the least recently used entry goes first beyond the bound", "[stage-cache]") {
  StageCacheOptions o;
  o.max_entries = 2;
  StageCache cache(o);
  auto key = [](std::uint64_t k) { return ContentHasher().add(k).digest(); };
  for (std::uint64_t k = 0; k < 3; ++k) cache.store_subproblem(key(k), {});
  CHECK(cache.find_subproblem(key(0)) == nullptr);
  CHECK(cache.find_subproblem(key(1)) != nullptr);  // 1 is now the most recent
  cache.store_subproblem(key(3), {});
  CHECK(cache.find_subproblem(key(2)) == nullptr);
  CHECK(cache.find_subproblem(key(1)) != nullptr);
  CHECK_THROWS(StageCache(StageCacheOptions{0}));
  // Concatenations do not alias.
  CHECK(ContentHasher().add(std::string("ab")).add(std::string("c")).digest() !=
        ContentHasher().add(std::string("a")).add(std::string("bc")).digest());
  CHECK(ContentHasher().add(0.0).digest() != ContentHasher().add(-0.0).digest());
}

TEST_CASE("study: the case-study scenes share stages I and II, solved once per back-end and repeat", "[study][stage-cache]") {
  const fs::path dir = fs::temp_directory_path() / ("iss-study-reuse-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path file = dir / "reuse.json";
  {
    std::ofstream f(file);
    f << R"({"format": "iss-study/1", "name": "reuse", "scenes": [)";
    const char* scenes[] = {"v1", "v2", "order-1-3-2", "order-2-1-3", "order-2-3-1", "order-3-1-2", "order-3-2-1"};
    for (size_t k = 0; k < 7; ++k)
      f << (k ? ", " : "") << '"' << ISS_SOURCE_DIR << "/studies/scenes/case-study-" << scenes[k] << ".json\"";
    f << R"(], "solvers": [{"name": "newton", "repeats": 2}]})";
  }
  StudyRunOptions ro;
  ro.output_root = dir.string();
  ro.resume = false;
  std::ostringstream progress;
  REQUIRE(run_study(read_study_file(file.string()), ro, progress) == 0);

  std::ifstream csv(dir / "reuse" / "runs.csv");
  std::string header;
  std::getline(csv, header);
  REQUIRE(header.substr(header.rfind(',') + 1) == "reused_from");
  const std::string v1 = "case-study-v1__newton__tol1e-10__nscene__vector";
  std::map<std::string, int> reused_per_stage, solved_per_stage;
  for (std::string line; std::getline(csv, line);) {
    const std::string run = line.substr(0, line.find(','));
    const std::string reused = line.substr(line.rfind(',') + 1);
    std::string stage;
    for (const char* s : {",elastica,", ",twisted,", ",interlaced,"})
      if (line.find(s) != std::string::npos) stage = s;
    INFO(run << stage);
    if (run == v1 || stage == ",interlaced,") {
      CHECK(reused.empty());
      ++solved_per_stage[stage];
    } else {
      CHECK(reused == v1);
      ++reused_per_stage[stage];
    }
  }
  CHECK(reused_per_stage[",elastica,"] == 6);
  CHECK(reused_per_stage[",twisted,"] == 6);
  CHECK(solved_per_stage[",interlaced,"] == 7);
  // Per repeat: a reused run records the times of the repeats it was taken from.
  auto times = [&](const std::string& run) {
    std::ifstream m(dir / "reuse" / "runs" / (run + ".json"));
    return nlohmann::json::parse(m).at("wall_times_s");
  };
  const auto t1 = times(v1), t2 = times("case-study-v2__newton__tol1e-10__nscene__vector");
  CHECK(t1[0] == t2[0]);
  CHECK(t1[1] == t2[1]);
  CHECK(t1[2] != t2[2]);
  // The summary counts each distinct problem once: newton solved 1 + 1 + 7 stages.
  std::ifstream sm(dir / "reuse" / "summary.md");
  const std::string summary((std::istreambuf_iterator<char>(sm)), std::istreambuf_iterator<char>());
  CHECK(summary.find("| newton | 21 | 21 | 9 | 9 |") != std::string::npos);
  fs::remove_all(dir);
}
