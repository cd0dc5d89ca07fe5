// Perturbed starting points (issue 7): PipelineOptions::start_perturbation moves every stage's start
// deterministically, leaves the stage's clamps alone, and is exactly nothing at amplitude 0; the study
// runner sweeps it with "perturbations" and "seeds".
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <unistd.h>

#include "backends.hpp"
#include "case_study.hpp"
#include "iss/solvers/registry.hpp"
#include "iss/result_io.hpp"
#include "study.hpp"
#include "source_tree.hpp"

using namespace iss;
using namespace iss::test;
namespace fs = std::filesystem;

namespace {

std::vector<double> stage_start(StageKind kind, const StrandSpec& s, const BishopRod& rod) {
  std::vector<double> q = elastica_start(s, rod);
  return kind == StageKind::Twisted ? twisted_start(s, rod, q) : q;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

bool same_bits(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::memcmp(a[i].data(), b[i].data(), 3 * sizeof(double)) != 0) return false;
  return true;
}

PipelineOptions newton_options() {
  PipelineOptions po;
  po.frame = Frame::Reference;
  po.solver.max_iterations = 200;
  po.solver.time_limit_s = 30;
  return po;
}

}  // namespace

TEST_CASE("perturb_start: the same seed gives the same bits, another seed another start", "[perturbation]") {
  const Scene sc = case_study_scene();
  for (StageKind kind : {StageKind::Elastica, StageKind::Twisted, StageKind::Interlaced}) {
    const BishopRod rod = make_rod(sc.strands[0]);
    const auto q0 = stage_start(kind, sc.strands[0], rod);
    auto a = q0, b = q0, c = q0, d = q0;
    perturb_start(kind, rod, a, 0.1, 7, 0);
    perturb_start(kind, rod, b, 0.1, 7, 0);
    perturb_start(kind, rod, c, 0.1, 8, 0);
    perturb_start(kind, rod, d, 0.1, 7, 1);  // another strand of the same scene draws other numbers
    INFO(to_string(kind));
    CHECK(same_bits(a, b));
    CHECK(!same_bits(a, q0));
    CHECK(!same_bits(a, c));
    CHECK(!same_bits(a, d));
  }
}

TEST_CASE("perturb_start: pinned bits of the generator (mt19937_64, seed_seq, own mapping to the unit interval)", "[perturbation]") {
  // The mapping is specified by the standard, so these numbers are the same on every conforming
  // library; a change here changes every perturbed study result.
  const Scene sc = case_study_scene();
  const BishopRod rod = make_rod(sc.strands[0]);
  const auto q0 = elastica_start(sc.strands[0], rod);
  auto q = q0;
  perturb_start(StageKind::Elastica, rod, q, 1.0, 1, 0);
  const double eb = rod.parameters().rest_edge_length;
  std::seed_seq seq{1u, 0u, 1u, 0u};  // seed 1 (low, high word), stage I, strand 0
  std::mt19937_64 gen(seq);
  auto draw = [&] { return 2.0 * (static_cast<double>(gen() >> 11) * 0x1.0p-53) - 1.0; };
  for (int k = 0; k < 3; ++k) (void)draw();  // vertex 1 (projected into the plane)
  for (int c = 0; c < 3; ++c) {            // vertex 2: the draws themselves
    const double u = (q[6 + c] - q0[6 + c]) / eb;
    CHECK(u >= -1.0);
    CHECK(u < 1.0);
    CHECK(u == Approx(draw()).epsilon(1e-12));
  }
}

TEST_CASE("perturb_start: clamped vertices and end-edge angles are left alone, the rest moves within the amplitude",
          "[perturbation]") {
  const Scene sc = case_study_scene();
  const double amp = 0.3;
  for (StageKind kind : {StageKind::Elastica, StageKind::Twisted, StageKind::Interlaced}) {
    for (size_t s = 0; s < sc.strands.size(); ++s) {
      const BishopRod rod = make_rod(sc.strands[s]);
      const int n = rod.edges();
      const double eb = rod.parameters().rest_edge_length;
      const auto q0 = stage_start(kind, sc.strands[s], rod);
      auto q = q0;
      perturb_start(kind, rod, q, amp, 3, static_cast<int>(s));
      INFO(to_string(kind) << " strand " << s);
      const std::vector<int> clamped =
          kind == StageKind::Elastica ? std::vector<int>{0, n} : std::vector<int>{0, 1, n - 1, n};
      for (int i = 0; i <= n; ++i) {
        const bool fixed = std::find(clamped.begin(), clamped.end(), i) != clamped.end();
        double moved = 0;
        for (int c = 0; c < 3; ++c) {
          const int k = BishopRod::vertex_dof(i) + c;
          if (fixed) CHECK(std::memcmp(&q[k], &q0[k], sizeof(double)) == 0);
          moved = std::max(moved, std::abs(q[k] - q0[k]));
        }
        if (!fixed) {
          CHECK(moved > 0);
          CHECK(moved <= amp * eb * (1 + 1e-12));
        }
        if (kind == StageKind::Elastica && (i == 1 || i == n - 1)) {  // within the strand's vertical plane
          const Vec3 d(q[3 * i] - q0[3 * i], q[3 * i + 1] - q0[3 * i + 1], q[3 * i + 2] - q0[3 * i + 2]);
          CHECK(std::abs(d.dot(strand_plane_normal(sc.strands[s]))) <= 1e-15);
        }
      }
      for (int j : {0, n - 1}) CHECK(std::memcmp(&q[rod.theta_dof(j)], &q0[rod.theta_dof(j)], sizeof(double)) == 0);
      for (int j = 1; j <= n - 2; ++j) {
        CHECK(q[rod.theta_dof(j)] != q0[rod.theta_dof(j)]);
        CHECK(std::abs(q[rod.theta_dof(j)] - q0[rod.theta_dof(j)]) <= amp * (1 + 1e-12));
      }
    }
  }
  const BishopRod rod = make_rod(sc.strands[0]);
  auto q = elastica_start(sc.strands[0], rod);
  CHECK_THROWS_AS(perturb_start(StageKind::Elastica, rod, q, -0.1, 1, 0), std::invalid_argument);
  CHECK_THROWS_AS(perturb_start(StageKind::Elastica, rod, q, NAN, 1, 0), std::invalid_argument);
}

TEST_CASE("start perturbation 0 is bit-identical to no perturbation, whatever the seed", "[perturbation]") {
  Scene sc = case_study_scene();
  PipelineOptions po = newton_options();
  po.last_stage = StageKind::Twisted;
  const auto* s = find_solver("newton");
  REQUIRE(s != nullptr);
  const auto plain = run_pipeline(sc, "newton", s->solve, po);
  po.start_perturbation = 0.0;
  po.perturbation_seed = 12345;
  const auto zero = run_pipeline(sc, "newton", s->solve, po);
  REQUIRE(plain.stages.size() == zero.stages.size());
  for (size_t k = 0; k < plain.stages.size(); ++k) {
    INFO(to_string(plain.stages[k].kind));
    CHECK(plain.stages[k].iterations == zero.stages[k].iterations);
    for (size_t r = 0; r < sc.strands.size(); ++r) {
      CHECK(same_bits(plain.stages[k].strands[r].vertices, zero.stages[k].strands[r].vertices));
      CHECK(same_bits(plain.stages[k].strands[r].directors, zero.stages[k].strands[r].directors));
    }
  }
  // An unperturbed result file does not mention perturbations; a perturbed one records them.
  CHECK(!result_to_json(zero)["solver"]["options"].contains("start_perturbation"));
  po.start_perturbation = 0.02;
  po.last_stage = StageKind::Elastica;
  const auto j = result_to_json(run_pipeline(sc, "newton", s->solve, po));
  CHECK(j["solver"]["options"]["start_perturbation"] == 0.02);
  CHECK(j["solver"]["options"]["perturbation_seed"] == 12345);
}

// From starts perturbed by 0.02, newton converges on stages I and II of case-study v1 and lands on
// the unperturbed equilibria; ipopt-exact converges on all three stages. Newton's stage III from such
// starts is the next test's (it once failed there).
TEST_CASE("newton (stages I, II) and ipopt-exact (all stages) converge on case-study v1 from starts perturbed by 0.02",
          "[perturbation]") {
  const Scene sc = read_scene_file(scene_path("case-study-v1"));
  for (const std::string& solver : built({"newton", "ipopt-exact"})) {
    const auto* s = find_solver(solver);
    REQUIRE(s != nullptr);
    PipelineOptions po = newton_options();
    if (solver == "newton") po.last_stage = StageKind::Twisted;
    const auto plain = run_pipeline(sc, solver, s->solve, po);
    po.start_perturbation = 0.02;
    for (std::uint64_t seed : {1u, 2u}) {
      po.perturbation_seed = seed;
      const auto r = run_pipeline(sc, solver, s->solve, po);
      REQUIRE(r.stages.size() == plain.stages.size());
      for (size_t k = 0; k < r.stages.size(); ++k) {
        const auto& st = r.stages[k];
        INFO(solver << " seed " << seed << " " << to_string(st.kind) << ": " << st.solver_message);
        CHECK(st.status == StageStatus::Converged);
        // The clamps are kept: stage I's supports are the scene's, whatever the start.
        for (size_t i = 0; i < sc.strands.size(); ++i) {
          CHECK((st.strands[i].vertices.front() - sc.strands[i].start).norm() <= 1e-12);
          CHECK((st.strands[i].vertices.back() - sc.strands[i].end).norm() <= 1e-12);
        }
        // A small perturbation lands on the same equilibrium in stages I and II. Stage III of variant 1
        // has two nearby ones (110.574 J, which both back-ends reach from the unperturbed start, and
        // 110.806 J, which some perturbed starts of the stress study reach): no higher than the first.
        if (st.kind != StageKind::Interlaced)
          CHECK(st.energy.total() == Approx(plain.stages[k].energy.total()).epsilon(1e-6));
        else
          CHECK(st.energy.total() <= plain.stages[k].energy.total() * (1 + 1e-9));
      }
    }
  }
}

// Newton's stage III used to fail from these starts (its l1-merit line search stalled far from
// feasibility, at energies of 1e7 J) where ipopt-exact converged; since the Hessian-shift bracketing
// of the newton-fast branch it converges from every seed of the stress study at 0.02.
TEST_CASE("newton converges on stage III of case-study v1 from starts perturbed by 0.02, seeds 1 to 3",
          "[perturbation]") {
  const Scene sc = read_scene_file(scene_path("case-study-v1"));
  PipelineOptions po = newton_options();
  po.start_perturbation = 0.02;
  for (std::uint64_t seed : {1, 2, 3}) {
    po.perturbation_seed = seed;
    const auto r = run_pipeline(sc, "newton", find_solver("newton")->solve, po);
    REQUIRE(r.stages.size() == 3);
    INFO("seed " << seed << ": " << r.stages[2].solver_message);
    CHECK(r.stages[2].status == StageStatus::Converged);
    // The equilibrium of the unperturbed start (tests/data/reference-energies.json).
    CHECK(r.stages[2].energy.total() == Approx(110.5740815244).epsilon(1e-9));
  }
}

TEST_CASE("study files sweep perturbations x seeds, and unperturbed runs keep their names", "[perturbation][study]") {
  const fs::path dir = fs::temp_directory_path() / ("iss-perturbation-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path study = dir / "p.json";
  {
    std::ofstream f(study);
    f << R"({"format": "iss-study/1", "name": "p", "scenes": [")" << ISS_SOURCE_DIR
      << R"(/studies/scenes/single-strand.json"],
             "solvers": [{"name": "newton", "options": {"max_iter": 100, "time_limit_s": 10}}],
             "perturbations": [0, 0.05], "seeds": [1, 2], "stages": "elastica"})";
  }
  const StudySpec spec = read_study_file(study.string());
  CHECK(spec.perturbations == std::vector<double>{0.0, 0.05});
  CHECK(spec.seeds == std::vector<std::uint64_t>{1, 2});
  StudyRunOptions ro;
  ro.output_root = dir.string();
  ro.resume = false;
  std::ostringstream progress;
  CHECK(run_study(spec, ro, progress) == 0);
  std::ifstream csv(dir / "p" / "runs.csv");
  std::string header, line;
  std::getline(csv, header);
  CHECK(header.find(",overlap,perturbation,seed,stage,") != std::string::npos);
  std::vector<std::string> runs;
  while (std::getline(csv, line)) runs.push_back(line.substr(0, line.find(',')));
  // Perturbation 0 runs once, under the name it always had; 0.05 once per seed.
  REQUIRE(runs.size() == 3);
  const std::string base = runs[0];
  CHECK(base.find("__p") == std::string::npos);
  CHECK(base.size() > 6);
  CHECK(base.substr(base.size() - 6) == "vector");
  CHECK(runs[1] == base + "__p0.05__s1");
  CHECK(runs[2] == base + "__p0.05__s2");
  CHECK(fs::exists(dir / "p" / "results" / (runs[2] + ".json")));

  // Malformed keys are refused with the file and the JSON path.
  for (const std::string bad : {R"("perturbations": [-0.1])", R"("perturbations": [])", R"("seeds": [1.5])",
                                R"("seeds": [1, 1])", R"("perturbations": "0.1")"}) {
    std::ofstream f(study);
    f << R"({"format": "iss-study/1", "name": "p", "scenes": ["x.json"], "solvers": ["newton"], )" << bad << "}";
    f.close();
    INFO(bad);
    try {
      (void)read_study_file(study.string());
      FAIL("accepted");
    } catch (const std::runtime_error& e) {
      CHECK(std::string(e.what()).find(study.string() + ": " + (bad[1] == 'p' ? "perturbations" : "seeds")) == 0);
    }
  }
  fs::remove_all(dir);
}

// The four newton failures of the stress study's perturbed runs (stage III, line search failed after
// running off to 1e4 - 1e6 J): kinked starts whose least-squares multipliers (~1e3 in the unit-free
// numbers, against ~0.1 at smooth starts) made the first Hessian of the Lagrangian so indefinite that
// the shifts and their inflated multipliers fed each other. Newton now starts those from zero
// multipliers and says so in its message; every stage converges.
TEST_CASE("newton converges from the kinked starts it used to fail on, starting from zero multipliers",
          "[perturbation][newton]") {
  struct Case {
    const char* scene;
    double amplitude;
    std::uint64_t seed;
  };
  for (const Case c : {Case{"case-study-v1", 0.1, 2}, Case{"case-study-v2", 0.3, 5},
                       Case{"case-study-order-2-1-3", 0.3, 1}, Case{"case-study-order-2-1-3", 0.3, 5}}) {
    const Scene sc = read_scene_file(scene_path(c.scene));
    PipelineOptions po = newton_options();
    po.start_perturbation = c.amplitude;
    po.perturbation_seed = c.seed;
    // The full 3D stage I, whose kinked starts these are (the planar elastica, the default, drops
    // the out-of-plane part of the perturbation).
    po.planar_elastica = false;
    const auto r = run_pipeline(sc, "newton", find_solver("newton")->solve, po);
    REQUIRE(r.stages.size() == 3);
    for (const auto& st : r.stages) {
      INFO(c.scene << " at " << c.amplitude << ", seed " << c.seed << ", " << to_string(st.kind) << ": "
                   << st.solver_message);
      CHECK(st.status == StageStatus::Converged);
      CHECK(st.solver_message.find("started from zero multipliers") != std::string::npos);
    }
  }
}
