// CI regression on energies: re-solves the case study and compares with the committed reference
// (tests/data/reference-energies.json, written by `iss reference-energies`; see its --help).
#include <catch2/catch.hpp>

#include <fstream>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>

#include "iss/check.hpp"
#include "iss/pipeline.hpp"
#include "iss/output_file.hpp"
#include "iss/result_io.hpp"
#include "iss/solvers/registry.hpp"
#include "source_tree.hpp"

using namespace iss;
using iss::test::source_path;

TEST_CASE("case-study energies match the committed reference to 1e-7, and iss check accepts every result", "[regression][check]") {
  std::ifstream in(source_path("tests/data/reference-energies.json"));
  REQUIRE(in.good());
  const auto ref = nlohmann::json::parse(in);
  REQUIRE(ref["format"] == "iss-reference-energies/1");
  const auto* solver = find_solver(ref["solver"].get<std::string>());
  REQUIRE(solver != nullptr);
  REQUIRE(ref["scenes"].size() == 7);
  for (const auto& [name, entry] : ref["scenes"].items()) {
    const Scene sc = read_scene_file(source_path(entry["file"].get<std::string>()));
    REQUIRE(sc.name == name);
    PipelineOptions po;
    po.solver.tolerance = po.solver.constraint_tolerance = ref["tolerance"].get<double>();
    po.frame = auto_frame(solver->needs_hessian, sc);
    const auto r = run_pipeline(sc, solver->name, solver->solve, po);
    REQUIRE(r.stages.size() == entry["stages"].size());
    for (const auto& st : r.stages) {
      const double E = entry["stages"][to_string(st.kind)]["energy"].get<double>();
      INFO(name << " " << to_string(st.kind) << ": " << st.energy.total() << " J against " << E << " J");
      CHECK(st.status == StageStatus::Converged);
      CHECK(std::abs(st.energy.total() - E) <= 1e-7 * std::abs(E));
    }
    const auto path = (std::filesystem::temp_directory_path() / ("iss-regression-" + name + ".json")).string();
    write_output_file(path, result_to_json(r).dump());
    const auto rep = check_result(sc, read_result_file(path));
    std::remove(path.c_str());
    for (const auto& m : rep.mismatches) UNSCOPED_INFO(m);
    CHECK(rep.ok());
  }
}
