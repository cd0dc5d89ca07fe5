// libFuzzer target for the scene reader: any input must either parse into a Scene or throw
// iss::SceneError. Any other exception escapes (libFuzzer reports it as a crash, with the input),
// and so do crashes, leaks and sanitizer reports: each is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "iss/scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const iss::Scene scene = iss::parse_scene(text, "fuzz-input.json");
    // A scene that was accepted must be usable: touch what the pipeline reads first.
    for (const auto& s : scene.strands) {
      if (!(s.length > 0) || s.edges < 4) __builtin_trap();  // accepted but invalid: a finding
      (void)scene.strand_index(s.id);
    }
  } catch (const iss::SceneError& e) {
    if (e.file() != "fuzz-input.json" || e.json_path().empty()) __builtin_trap();  // a message must name both
  }
  return 0;
}
