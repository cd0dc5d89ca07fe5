#pragma once
// Tags of the optional back-ends. A test case that needs one carries its tag, e.g.
//   TEST_CASE("...", "[pipeline]" ISS_NEEDS_IPOPT)
// which hides it ([.], not run by default nor listed to CTest) in a build configured without that
// back-end (ISS_WITH_IPOPT=OFF), so the suite runs what the build has; `iss_tests "[needs-ipopt]"`
// runs the hidden ones on purpose. Test files of one back-end only (test_ipopt.cpp ...) are left out
// of such a build altogether (tests/CMakeLists.txt).
#include <string>
#include <vector>

#include "iss/solvers/config.hpp"
#include "iss/solvers/registry.hpp"

#if ISS_WITH_IPOPT
#define ISS_NEEDS_IPOPT "[needs-ipopt]"
#else
#define ISS_NEEDS_IPOPT "[.][needs-ipopt]"
#endif
#if ISS_WITH_NLOPT
#define ISS_NEEDS_NLOPT "[needs-nlopt]"
#else
#define ISS_NEEDS_NLOPT "[.][needs-nlopt]"
#endif
#if ISS_WITH_CERES
#define ISS_NEEDS_CERES "[needs-ceres]"
#else
#define ISS_NEEDS_CERES "[.][needs-ceres]"
#endif
#if ISS_WITH_GSL
#define ISS_NEEDS_GSL "[needs-gsl]"
#else
#define ISS_NEEDS_GSL "[.][needs-gsl]"
#endif

namespace iss::test {

// The names among `names` that this build has, in order: for tests that check each listed back-end
// on its own (newton is always there).
inline std::vector<std::string> built(const std::vector<std::string>& names) {
  std::vector<std::string> out;
  for (const auto& n : names)
    if (find_solver(n) != nullptr) out.push_back(n);
  return out;
}

}  // namespace iss::test
