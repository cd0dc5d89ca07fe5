#pragma once
// Paths of the source tree's scenes and data files, for the tests: ISS_SOURCE_DIR is the project's
// root (tests/CMakeLists.txt), so the suite runs from any working directory.
#include <string>
#include <string_view>

namespace iss::test {

// ISS_SOURCE_DIR/<relative>. Built by appending: g++ 12 warns falsely (-Warray-bounds) on some
// inlined chains of std::string operator+ with string literals.
inline std::string source_path(std::string_view relative) {
  std::string path(ISS_SOURCE_DIR);
  path.append("/").append(relative);
  return path;
}

// studies/scenes/<stem>.json, the case study and its twins.
inline std::string scene_path(std::string_view stem) {
  return source_path("studies/scenes/").append(stem).append(".json");
}

// studies/stress/scenes/<stem>.json, the stress study's scenes.
inline std::string stress_scene_path(std::string_view stem) {
  return source_path("studies/stress/scenes/").append(stem).append(".json");
}

}  // namespace iss::test
