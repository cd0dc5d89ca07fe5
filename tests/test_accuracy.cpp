// A requested accuracy (accuracy.hpp, docs/accuracy.md): Richardson extrapolation over nested levels,
// checked on sequences with known limits and on one strand against the elliptic-integral elastica.
#include <catch2/catch.hpp>
#include <cmath>
#include <map>

#include <sys/wait.h>

#include "case_study.hpp"
#include "cli.hpp"
#include "iss/accuracy.hpp"
#include "iss/check.hpp"
#include "iss/result_io.hpp"
#include "iss/solvers/registry.hpp"
#include "source_tree.hpp"

using namespace iss;
using namespace iss::test;

TEST_CASE("Richardson: the observed order and limit of a smooth error, and no regime for a jumping one", "[accuracy]") {
  // E(h) = 3 + 0.7 h^2 + 0.2 h^3 at h = 1, 1/2, 1/4, 1/8, 1/16: order -> 2, limit -> 3 at O(h^3).
  std::vector<double> e;
  for (int k = 0; k < 5; ++k) {
    const double h = std::ldexp(1.0, -k);
    e.push_back(3.0 + 0.7 * h * h + 0.2 * h * h * h);
  }
  const auto r = richardson(e);
  CHECK(r.asymptotic);
  CHECK(r.order == Approx(2.0).margin(0.1));
  CHECK(std::abs(r.limit - 3.0) <= 1e-3);
  CHECK(std::abs(r.limit - 3.0) <= 2 * r.uncertainty);  // the uncertainty bounds the limit's error here
  // A first-order error is extrapolated at its own order.
  std::vector<double> first;
  for (int k = 0; k < 4; ++k) first.push_back(1.0 + 0.5 * std::ldexp(1.0, -k));
  CHECK(richardson(first).order == Approx(1.0).margin(1e-9));
  CHECK(richardson(first).limit == Approx(1.0).margin(1e-12));
  // Differences that do not shrink steadily (a location that jumps with h): no regime.
  const std::vector<double> jumping{110.57, 93.01, 89.51, 86.60, 86.25, 86.10};
  CHECK_FALSE(richardson(jumping).asymptotic);
  const std::vector<double> too_few{1.0, 0.5, 0.25};
  CHECK_THROWS_AS(richardson(too_few), std::invalid_argument);
}

TEST_CASE("accuracy options refuse what cannot be estimated", "[accuracy]") {
  AccuracyOptions o;
  CHECK(o.IsValid());
  o.target = 0.0;
  CHECK_FALSE(o.IsValid());
  o.target = 1e-4;
  o.max_levels = 3;
  std::string why;
  CHECK_FALSE(o.IsValid(&why));
  CHECK(why.find("4 levels") != std::string::npos);
}

TEST_CASE("requested accuracy on one strand: iss solve --accuracy reaches the elliptic-integral energy within its own estimate", "[accuracy][exact]") {
  // Stage I of strand 1 of the case study from 21 edges: the continuum energy is the elliptic-integral
  // one, so the estimate can be checked against the truth, not only against itself.
  Scene sc = case_study_scene();
  sc.strands = {sc.strands[0]};
  sc.crossings.clear();
  const double exact = continuum_elastica_energy(rectangular_section(sc.strands[0].material).B2, sc.strands[0].length,
                                                 sc.strands[0].span());
  PipelineOptions po;
  po.last_stage = StageKind::Elastica;
  po.frame = Frame::Reference;
  po.verdict.stationarity = 1e-10;  // docs/verdict.md
  AccuracyOptions ao;
  ao.target = 1e-4;
  const auto run = run_accuracy_pipeline(sc, "newton", find_solver("newton")->solve, po, ao);
  INFO(run.message);
  REQUIRE(run.reached);
  REQUIRE(run.result.accuracy);
  const auto& a = *run.result.accuracy;
  REQUIRE(a.estimate.size() == 1);
  const auto& est = a.estimate[0];
  INFO("E_inf " << est.energy << " exact " << exact << " order " << est.order << " error " << est.relative_error);
  CHECK(est.asymptotic);
  CHECK(est.order == Approx(2.0).margin(0.25));  // the model's formal order (docs/model.md, "Energies")
  CHECK(est.relative_error <= ao.target);
  // The estimate is honest: the finest level's true error is within the estimated one, and the
  // extrapolated limit is within its uncertainty of the truth (up to the solver's error).
  const double finest = a.levels.back().energies[0];
  CHECK(std::abs(finest - exact) / exact <= est.relative_error);
  CHECK(std::abs(est.energy - exact) <= est.uncertainty + 1e-9 * exact);
  // The levels double from the scene's edges, and the result is the finest level's shape.
  for (size_t l = 0; l < a.levels.size(); ++l) CHECK(a.levels[l].edges == (21 << l));
  CHECK(static_cast<int>(run.result.stages[0].strands[0].directors.size()) == a.levels.back().edges);
  // iss check verifies that shape against the scene at the finest level's edges.
  const auto loaded = parse_result(result_to_json(run.result).dump(), "accuracy-test.json");
  CHECK(loaded.refinement == a.refinement);
  CHECK(check_result(sc, loaded, po.verdict).ok());
}

TEST_CASE("interpolated crossings sit at material points that converge under refinement", "[accuracy][pipeline]") {
  // Variant 1's three material points, chosen on the stage II shapes at 84, 168 and 336 edges: their
  // arc lengths change by less each doubling (by at least half; measured 2.6 ... 10 times less),
  // where a nearest vertex jumps by up to half an edge.
  std::vector<std::vector<double>> arc;  // per level: the arc lengths of the overlaps' points
  for (int n : {84, 168, 336}) {
    Scene sc = case_study_scene("1>2>3", Vec3(0.10, 0.05, 2.00), n);
    sc.crossings[0].point = CrossingPoint::Interpolated;
    PipelineOptions po;
    po.last_stage = StageKind::Twisted;
    po.frame = Frame::Reference;
    const auto r = run_pipeline(sc, "newton", find_solver("newton")->solve, po);
    REQUIRE(r.all_converged());
    std::vector<StrandGeometry> g;
    for (const auto& s : r.stages[1].strands) g.push_back({s.vertices, s.directors, s.rest_edge_length, s.stiffness});
    const auto ov = select_overlaps(sc, dofs_from_geometry(sc, g));
    REQUIRE(ov.size() == 2);
    std::vector<double> s;
    for (const auto& o : ov) {
      CHECK(o.point == CrossingPoint::Interpolated);
      s.push_back(o.top_sigma * sc.strands[o.top].length / n);
      s.push_back(o.bottom_sigma * sc.strands[o.bottom].length / n);
    }
    arc.push_back(s);
  }
  for (size_t k = 0; k < arc[0].size(); ++k) {
    const double d1 = std::abs(arc[1][k] - arc[0][k]), d2 = std::abs(arc[2][k] - arc[1][k]);
    INFO("point " << k << ": moved by " << d1 << " then " << d2 << " m");
    CHECK(d2 <= 0.5 * d1);
    CHECK(d2 <= 0.1 * 5.5 / 336);  // a tenth of the shortest strand's edge
  }
}

TEST_CASE("iss solve --accuracy: exit 1 with the reason when no regime shows, 2 for what it cannot do", "[accuracy][cli]") {
  const std::string iss = quoted(iss_binary());
  const std::string scene = quoted(scene_path("single-strand"));
  const auto dir = std::filesystem::temp_directory_path() / "iss-test-accuracy-cli";
  std::filesystem::create_directories(dir);
  const std::string err = (dir / "err.txt").string(), out = (dir / "r.json").string();
  auto run = [&](const std::string& args) {
    const int status = std::system((iss + " solve " + scene + " " + args + " >/dev/null 2>" + quoted(err)).c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  CHECK(run("--accuracy 1.5") == 2);  // not a relative error
  CHECK(run("--accuracy 1e-3 --solver all") == 2);
  CHECK(run("--accuracy 1e-3 --nested 16") == 2);
  CHECK(run("--accuracy 1e-3 --accuracy-levels 3") == 2);  // Richardson with an uncertainty needs 4
  // Stage I of one strand to 1e-3 within 4 levels: reached (21 ... 168 edges), exit 0, a checkable file.
  CHECK(run("--stages elastica --accuracy 1e-3 --accuracy-levels 4 --out " + quoted(out)) == 0);
  const auto j = nlohmann::json::parse(slurp(out));
  CHECK(j["accuracy"]["refinement"] == 8);
  CHECK(j["accuracy"]["levels"].size() == 4);
  CHECK(j["accuracy"]["estimate"]["elastica"]["relative_error"].get<double>() <= 1e-3);
  CHECK(std::system((iss + " check " + scene + " " + quoted(out) + " >/dev/null").c_str()) == 0);
  // 1e-9 is out of reach of 4 levels: exit 1, and the message says why.
  CHECK(run("--stages elastica --accuracy 1e-9 --accuracy-levels 4") == 1);
  CHECK_THAT(slurp(err), Catch::Matchers::Contains("not reached within 4 levels"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("the support clamp gives stages II and III their formal second order, the end-edge clamp does not",
          "[accuracy][pipeline][clamp]") {
  // Variant 1 with interpolated crossings, end-edge (the paper's) and support clamps, at 84 ... 672
  // edges: the observed order of the finest three levels. The interior stencils are midpoint rules,
  // O(h^2) (docs/model.md, "Energies"); the end-edge clamp adds an O(h) boundary term
  // (docs/accuracy.md, "Clamps"), which the support clamp removes.
  std::map<std::string, std::array<RichardsonEstimate, 3>> est;
  for (const char* name : {"case-study-v1-interpolated", "case-study-v1-consistent"}) {
    const Scene base = read_scene_file(scene_path(name));
    std::array<std::vector<double>, 3> energies;
    for (int n : {84, 168, 336, 672}) {
      Scene sc = base;
      for (auto& s : sc.strands) s.edges = n;
      PipelineOptions po;
      po.frame = Frame::Reference;
      const auto r = run_pipeline(sc, "newton", find_solver("newton")->solve, po);
      INFO(name << " at " << n << " edges");
      REQUIRE(r.all_converged());
      for (int k = 0; k < 3; ++k) energies[k].push_back(r.stages[k].energy.total());
    }
    for (int k = 0; k < 3; ++k) est[name][k] = richardson(energies[k]);
  }
  for (int k = 0; k < 3; ++k) {
    INFO("stage " << k + 1 << ": order " << est["case-study-v1-consistent"][k].order << " with the support clamp, "
                  << est["case-study-v1-interpolated"][k].order << " with the end-edge clamp");
    CHECK(est["case-study-v1-consistent"][k].order == Approx(2.0).margin(0.25));
  }
  // Stage I does not see the clamp of the later stages; stage II does.
  CHECK(est["case-study-v1-interpolated"][0].order == Approx(2.0).margin(0.25));
  CHECK(est["case-study-v1-interpolated"][1].order < 1.75);
}

TEST_CASE("the automatic frame passes to edge-vector unknowns at a level that needs them, as a single solve would",
          "[accuracy][pipeline]") {
  // Before, --accuracy kept the frame of the scene's own edge count at every level, so a level past
  // kEdgeUnknownsAbove ran in vertex unknowns, whose soft modes are left to rounding there
  // (docs/accuracy.md, "`iss solve SCENE --accuracy TOL`").
  Scene sc = case_study_scene();
  sc.strands = {sc.strands[0]};
  sc.crossings.clear();
  sc.strands[0].edges = 130;
  PipelineOptions po;
  po.last_stage = StageKind::Twisted;
  set_auto_frame(po, true, sc);
  REQUIRE(po.frame == Frame::Reference);
  REQUIRE(po.edge_unknowns_for_long_strands);
  const auto solve = find_solver("newton")->solve;

  Scene fine = sc;
  fine.strands[0].edges = kEdgeUnknownsAbove + 1;
  PipelineOptions stage_one = po;  // only the frame is looked at: one iteration will do
  stage_one.last_stage = StageKind::Elastica;
  stage_one.solver.max_iterations = 1;
  CHECK(run_pipeline(sc, "newton", solve, stage_one).frame == Frame::Reference);
  CHECK(run_pipeline(fine, "newton", solve, stage_one).frame == Frame::Edges);
  stage_one.edge_unknowns_for_long_strands = false;  // a frame given by name stays as given
  CHECK(run_pipeline(fine, "newton", solve, stage_one).frame == Frame::Reference);
  // The coarse levels of --nested from a long scene keep its edge vectors.
  PipelineOptions from_fine = stage_one;
  set_auto_frame(from_fine, true, fine);
  REQUIRE(from_fine.frame == Frame::Edges);
  CHECK(run_pipeline(sc, "newton", solve, from_fine).frame == Frame::Edges);

  AccuracyOptions ao;
  ao.target = 1e-12;  // beyond reach: every level runs
  ao.max_levels = 4;  // 130 ... 1040 edges
  const auto run = run_accuracy_pipeline(sc, "newton", solve, po, ao);
  INFO(run.message);
  REQUIRE(run.result.accuracy);
  CHECK(run.result.accuracy->levels.size() == 4);  // a level that does not converge ends the run
  CHECK(run.result.frame == Frame::Edges);
  CHECK(run.result.all_converged());
  for (const auto& lv : run.result.accuracy->levels)  // a level's whole time holds its solves
    CHECK((lv.wall_time_s > 0 && lv.elapsed_s >= lv.wall_time_s));
}
