// Invariants every run must keep, whatever the back-end and however the run ends (issue 7):
// finite result files, `converged` only when the recomputed point deserves it, bit-for-bit
// repeatable results, honest results from runs stopped by an iteration or a time limit, and exact
// unit scaling between the same scene in metres and in millimetres. Scenes come from
// studies/stress/scenes/ (scripts/make-stress-scenes.py).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "backends.hpp"
#include "iss/check.hpp"
#include "iss/solvers/registry.hpp"
#include "iss/output_file.hpp"
#include "iss/result_io.hpp"
#include "iss/scene.hpp"
#include "source_tree.hpp"

using namespace iss;
using nlohmann::json;
using iss::test::stress_scene_path;

namespace {

PipelineResult run(const Scene& sc, const std::string& solver, int max_iter, double time_limit_s) {
  const auto* s = find_solver(solver);
  REQUIRE(s != nullptr);
  PipelineOptions po;
  po.solver.max_iterations = max_iter;
  po.solver.time_limit_s = time_limit_s;
  set_auto_frame(po, s->needs_hessian, sc);  // what `iss solve --frame auto` does
  return run_pipeline(sc, solver, s->solve, po);
}

// Every number in the file is finite, and nothing is null (nlohmann writes NaN and Inf as null).
void require_finite(const json& j, const std::string& where, std::vector<std::string>& bad) {
  if (j.is_number_float() && !std::isfinite(j.get<double>())) bad.push_back(where + " = " + std::to_string(j.get<double>()));
  else if (j.is_null()) bad.push_back(where + " is null");
  else if (j.is_object())
    for (auto it = j.begin(); it != j.end(); ++it) require_finite(*it, where + "." + it.key(), bad);
  else if (j.is_array())
    for (size_t k = 0; k < j.size(); ++k) require_finite(j[k], where + "[" + std::to_string(k) + "]", bad);
}

// "... in 9.92e-05 s ..." -> "... in <t> s ...": every number directly followed by " s".
std::string without_durations(const std::string& m) {
  std::string out;
  size_t k = 0;
  while (k < m.size()) {
    if (std::isdigit(static_cast<unsigned char>(m[k])) && (k == 0 || m[k - 1] == ' ')) {
      size_t e = k;
      while (e < m.size() && (std::isdigit(static_cast<unsigned char>(m[e])) || std::strchr(".e+-", m[e]))) ++e;
      if (m.compare(e, 2, " s") == 0 && (e + 2 == m.size() || !std::isalpha(static_cast<unsigned char>(m[e + 2])))) {
        out += "<t>";
        k = e;
        continue;
      }
    }
    out += m[k++];
  }
  return out;
}

// Timings are not bits of the result: the fields wall_time_s and time_s, and the durations that
// newton's solver_message quotes ("... 7 factorisations in 9.92e-05 s ...").
json without_timings(json j) {
  if (j.is_object()) {
    j.erase("wall_time_s");
    j.erase("time_s");
    if (j.contains("solver_message") && j["solver_message"].is_string())
      j["solver_message"] = without_durations(j["solver_message"].get<std::string>());
    for (auto& v : j) v = without_timings(v);
  } else if (j.is_array()) {
    for (auto& v : j) v = without_timings(v);
  }
  return j;
}

CheckReport recheck(const Scene& sc, const PipelineResult& r) {
  const auto path = (std::filesystem::temp_directory_path() / ("iss-invariants-" + r.solver + ".json")).string();
  write_output_file(path, result_to_json(r).dump());
  const auto loaded = read_result_file(path);
  std::remove(path.c_str());
  return check_result(sc, loaded);
}

// Every field formats.md asks of a stage is present, with the right shape.
void require_complete(const Scene& sc, const json& j) {
  for (const char* k : {"format", "scene", "solver", "formulation", "stages"}) CHECK(j.contains(k));
  REQUIRE(j["stages"].is_array());
  for (const auto& st : j["stages"]) {
    INFO("stage " << st.value("stage", "?"));
    for (const char* k : {"stage", "status", "iterations", "evaluations", "wall_time_s", "energy",
                          "max_constraint_violation", "kkt_residual", "solver_message", "strands", "overlaps", "history"})
      CHECK(st.contains(k));
    for (const char* k : {"energy", "gradient", "constraints", "jacobian", "hessian"}) CHECK(st["evaluations"].contains(k));
    for (const char* k : {"bending", "twisting", "total"}) CHECK(st["energy"].contains(k));
    REQUIRE(st["strands"].size() == sc.strands.size());
    for (size_t s = 0; s < sc.strands.size(); ++s) {
      const auto& js = st["strands"][s];
      for (const char* k : {"id", "rest_edge_length", "bending_stiffness", "twisting_stiffness", "vertices", "directors"})
        CHECK(js.contains(k));
      CHECK(js["vertices"].size() == size_t(sc.strands[s].edges + 1));
      CHECK(js["directors"].size() == size_t(sc.strands[s].edges));
    }
  }
}

// The fast subset: one strand each, small, with twist; and the case study in metres (three strands,
// a crossing, stage III).
const std::vector<std::string> kScenes = {"compression-0p9", "twist-m135", "edges-8", "aspect-0p1", "units-m"};

struct BudgetedBackend {
  std::string name;
  int max_iter;
  double time_limit_s;
};
// The two exact-Hessian back-ends with their normal budget, and one cheap budgeted one.
// (Those of them this build has.)
const std::vector<BudgetedBackend> kBackends = [] {
  std::vector<BudgetedBackend> out;
  for (const BudgetedBackend& b : {BudgetedBackend{"newton", 200, 30}, BudgetedBackend{"ipopt-exact", 500, 30}, BudgetedBackend{"ipopt-lbfgs", 60, 30}})
    if (find_solver(b.name) != nullptr) out.push_back(b);
  return out;
}();

}  // namespace

TEST_CASE("every run of the stress subset: finite, honest, repeatable", "[stress]") {
  for (const auto& stem : kScenes) {
    const Scene sc = read_scene_file(stress_scene_path(stem));
    for (const auto& b : kBackends) {
      DYNAMIC_SECTION(stem << " with " << b.name) {
        const auto r = run(sc, b.name, b.max_iter, b.time_limit_s);
        REQUIRE(r.stages.size() == 3);
        const json j = result_to_json(r);
        std::vector<std::string> bad;
        require_finite(j, "$", bad);
        for (const auto& m : bad) UNSCOPED_INFO(m);
        CHECK(bad.empty());
        require_complete(sc, j);
        // The recomputed verdict agrees with the file, and a converged stage really is within tolerance.
        const auto rep = recheck(sc, r);
        for (const auto& m : rep.mismatches) UNSCOPED_INFO(m);
        CHECK(rep.ok());
        const VerdictTolerances tol;
        for (const auto& st : r.stages) {
          INFO(to_string(st.kind) << ": " << to_string(st.status) << " viol " << st.max_violation << " stationarity "
                                  << st.stationarity);
          CHECK(std::isfinite(st.energy.total()));
          if (st.status == StageStatus::Converged) {
            CHECK(st.max_violation <= tol.feasibility);
            CHECK(st.stationarity <= tol.stationarity);
          }
        }
        // The same input twice gives the same bits (timings aside).
        const auto again = run(sc, b.name, b.max_iter, b.time_limit_s);
        CHECK(without_timings(result_to_json(again)).dump() == without_timings(j).dump());
      }
    }
  }
}

TEST_CASE("a run stopped after 2 iterations still gives a complete, honest result", "[stress]") {
  const Scene sc = read_scene_file(stress_scene_path("units-m"));
  for (const auto& b : kBackends) {
    DYNAMIC_SECTION(b.name) {
      const auto r = run(sc, b.name, 2, 30);
      REQUIRE(r.stages.size() == 3);
      // Two iterations cannot solve stage I of the case study from the flat strand.
      CHECK(r.stages[0].status != StageStatus::Converged);
      CHECK(!r.all_converged());
      for (const auto& st : r.stages) CHECK(st.iterations <= 2 * std::max(1, st.subproblems));
      const json j = result_to_json(r);
      std::vector<std::string> bad;
      require_finite(j, "$", bad);
      for (const auto& m : bad) UNSCOPED_INFO(m);
      CHECK(bad.empty());
      require_complete(sc, j);
      const auto rep = recheck(sc, r);
      for (const auto& m : rep.mismatches) UNSCOPED_INFO(m);
      CHECK(rep.ok());
    }
  }
}

TEST_CASE("a run with a tiny time limit stops on it (or is already converged)", "[stress]") {
  const Scene sc = read_scene_file(stress_scene_path("units-m"));
  for (const auto& b : kBackends) {
    DYNAMIC_SECTION(b.name) {
      const auto r = run(sc, b.name, 3000, 1e-6);
      REQUIRE(r.stages.size() == 3);
      for (const auto& st : r.stages) {
        INFO(to_string(st.kind) << ": " << to_string(st.status) << " after " << st.iterations << " iterations: " << st.solver_message);
        CHECK((st.status == StageStatus::TimeLimit || st.status == StageStatus::Converged));
        // One iteration's worth at most past a limit that is already spent when the stage starts.
        if (st.status == StageStatus::TimeLimit) CHECK(st.iterations <= std::max(1, st.subproblems));
      }
      const auto rep = recheck(sc, r);
      for (const auto& m : rep.mismatches) UNSCOPED_INFO(m);
      CHECK(rep.ok());
    }
  }
}

TEST_CASE("unit scaling of the model: the same shape in millimetres and MPa has exactly 1e3 times the energy", "[stress]") {
  // The model itself: the metre solution scaled by 1000, with the millimetre scene's stiffness and
  // rest lengths, has 1e3 times every energy (N mm = 1e-3 J).
  const Scene m = read_scene_file(stress_scene_path("units-m"));
  const Scene mm = read_scene_file(stress_scene_path("units-mm"));
  const auto rm = run(m, "newton", 200, 30);
  for (const auto& st : rm.stages) {
    REQUIRE(st.status == StageStatus::Converged);
    for (size_t s = 0; s < st.strands.size(); ++s) {
      StrandGeometry g{st.strands[s].vertices, st.strands[s].directors, 0, {}};
      for (auto& v : g.vertices) v *= 1e3;
      const BishopRod rod = make_rod(mm.strands[s]);
      g.rest_edge_length = rod.parameters().rest_edge_length;
      g.stiffness = rod.parameters().stiffness;
      const auto E = geometry_energy(g);
      INFO(to_string(st.kind) << " strand " << st.strands[s].id);
      CHECK(E.bending == Approx(1e3 * st.strands[s].energy.bending).epsilon(1e-12));
      // A rounding-level twist (planar stage I) is compared on the scale of the bending energy.
      CHECK(E.twisting == Approx(1e3 * st.strands[s].energy.twisting).epsilon(1e-12).margin(1e-12 * E.bending));
    }
  }
}

TEST_CASE("stage II ends on the director the scene asks for, not on its opposite", "[stress]") {
  // The end-frame constraint (t x d) . m1 = 0 is also satisfied by m1 = -d, so a twist of a + 180
  // degrees could be "converged" on the director of a: the end director is checked as a vector.
  for (const char* stem : {"twist-180", "twist-135", "twist-m90", "twist-270"}) {
    const Scene sc = read_scene_file(stress_scene_path(stem));
    const auto& spec = sc.strands[0];
    for (const std::string& solver : iss::test::built({"newton", "ipopt-exact"})) {
      DYNAMIC_SECTION(stem << " with " << solver) {
        const auto r = run(sc, solver, 200, 30);
        const auto& st = r.stages[1];
        const int n = spec.edges;
        const auto& v = st.strands[0].vertices;
        const Vec3 tn = (v[n] - v[n - 1]).normalized();
        const Vec3 want = target_director(spec, tn, spec.twist_end_deg);
        const double off = std::abs(signed_angle(want, st.strands[0].directors[n - 1], tn));
        INFO(to_string(st.status) << " after " << st.iterations << " iterations, E " << st.energy.total() << " J; end director "
                       << off * 180 / 3.141592653589793 << " degrees from the one asked for");
        // Both exact-Hessian back-ends converge on each of these twists (within 80 iterations).
        REQUIRE(st.status == StageStatus::Converged);
        CHECK(off <= 1e-6);
      }
    }
  }
}

TEST_CASE("a strand and its reversal reach the same shape: start and end swapped, twists negated and swapped",
          "[stress][metamorphic]") {
  // Reversing a strand maps its tangents t to -t and n0 = z x chord to -n0, so a director d at the old
  // start is -d at the new end, and the twist about the reversed tangent changes sign:
  // twist_start' = -twist_end, twist_end' = -twist_start. Vertex i becomes vertex n - i, director j
  // becomes -(director n - 1 - j). Twists that put a non-zero angle on the clamped start (180 and
  // 360 degrees after reversal) check that stage II starts from the image of the original's start.
  // (The start is the exact image only when twist_end - twist_start is a multiple of 180 degrees:
  // otherwise the remainder the solver closes sits at the original's end but at the reversed
  // strand's end, i.e. the original's start. Then only the problem is the same, not the path, and a
  // strand with several equilibria may end on another one: at 300 degrees newton reaches 144.485 J
  // and its reversal 144.965 J, both converged.)
  for (double twist : {45.0, 180.0, 360.0}) {
    StrandSpec a;
    a.id = "1";
    a.start = Vec3(-1.95, 0, 0);
    a.end = Vec3(1.95, 0, 0);
    a.length = 6.0;
    a.twist_end_deg = twist;
    StrandSpec b = a;
    std::swap(b.start, b.end);
    b.twist_start_deg = -a.twist_end_deg;
    b.twist_end_deg = -a.twist_start_deg;
    Scene sa, sb;
    sa.name = sb.name = "reversal";
    sa.strands = {a};
    sb.strands = {b};
    for (const char* solver : {"newton", "ipopt-exact"}) {
      DYNAMIC_SECTION(twist << " degrees, " << solver) {
        const auto ra = run(sa, solver, 200, 30), rb = run(sb, solver, 200, 30);
        for (size_t k = 0; k < 2; ++k) {
          const auto &x = ra.stages[k], &y = rb.stages[k];
          INFO(to_string(x.kind) << ": " << to_string(x.status) << " " << x.energy.total() << " J against " << to_string(y.status) << " "
                                  << y.energy.total() << " J");
          REQUIRE(x.status == StageStatus::Converged);
          REQUIRE(y.status == StageStatus::Converged);
          CHECK(y.energy.total() == Approx(x.energy.total()).epsilon(1e-9));
          const auto &va = x.strands[0].vertices, &vb = y.strands[0].vertices;
          const auto &da = x.strands[0].directors, &db = y.strands[0].directors;
          const size_t n = da.size();
          double dv = 0, dd = 0;
          for (size_t i = 0; i <= n; ++i) dv = std::max(dv, (va[i] - vb[n - i]).norm());
          for (size_t j = 0; j < n; ++j) dd = std::max(dd, (da[j] + db[n - 1 - j]).norm());
          CHECK(dv <= 1e-8 * a.length);
          CHECK(dd <= 1e-7);
        }
      }
    }
  }
}
