#include <catch2/catch.hpp>

#include "iss/section.hpp"

using namespace iss;

TEST_CASE("case-study section has the stiffnesses of the paper's timber panel", "[section]") {
  Material m;  // E = 8 GPa, nu = 0.3, b = 0.150 m, t = 0.006 m
  const auto k = rectangular_section(m);
  CHECK(k.B1 == Approx(13500.0).epsilon(1e-12));
  CHECK(k.B2 == Approx(21.6).epsilon(1e-12));
  CHECK(k.beta == Approx(33.23076923076923).epsilon(1e-12));
  // Stiff-to-soft ratio (b/t)^2 = 625: why quasi-Newton struggles on this model.
  CHECK(k.B1 / k.B2 == Approx(625.0).epsilon(1e-12));
}

TEST_CASE("Saint-Venant torsion constant of the case-study rectangle", "[section]") {
  Material m;
  m.torsion = TorsionModel::SaintVenant;
  const double r = 0.006 / 0.150;
  const double J = 0.150 * 0.006 * 0.006 * 0.006 * (1.0 / 3.0 - 0.21 * r * (1.0 - r * r * r * r / 12.0));
  CHECK(torsion_constant(m) == Approx(J).epsilon(1e-14));
  const double G = 8.0e9 / 2.6;
  CHECK(rectangular_section(m).beta == Approx(G * J).epsilon(1e-14));
  // 0.21 * t/b lowers J by 2.5 % below the thin-strip value for this panel.
  CHECK(rectangular_section(m).beta == Approx(33.23076923076923 * (1 - 3 * 0.21 * r * (1 - r * r * r * r / 12))).epsilon(1e-12));
}
