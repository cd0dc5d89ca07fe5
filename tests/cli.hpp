#pragma once
// Running the `iss` command from a test: its path, shell quoting, and reading what it wrote.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace iss::test {

// The `iss` binary sits beside iss_tests at the top of the build tree (CMAKE_RUNTIME_OUTPUT_DIRECTORY).
inline std::string iss_binary() {
  return (std::filesystem::read_symlink("/proc/self/exe").parent_path() / "iss").string();
}

// Single-quoted for sh.
inline std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace iss::test
