// libFuzzer target for the result reader (`iss check` reads result files that anyone may hand it):
// any input must either parse into a LoadedResult that keeps the reader's promises or throw
// std::runtime_error naming the file and a JSON path. Any other exception escapes (libFuzzer
// reports it as a crash, with the input), and so do crashes, leaks and sanitizer reports.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "iss/result_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string file = "fuzz-result.json";
  try {
    const iss::LoadedResult r = iss::parse_result(text, file);
    for (const auto& st : r.stages) {
      if (st.ids.size() != st.geometry.size()) __builtin_trap();
      for (const auto& g : st.geometry)
        if (g.directors.size() < 2 || g.vertices.size() != g.directors.size() + 1) __builtin_trap();
      for (const auto& o : st.overlaps)
        if (o.top_vertex < 0 || o.bottom_vertex < 0) __builtin_trap();
    }
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    if (m.rfind(file + ": ", 0) != 0 || m.size() <= file.size() + 2) __builtin_trap();  // names the file, then a path
  }
  return 0;
}
