#pragma once
// Rectangular cross-section stiffness of a thin panel (docs/model.md, "Curvature, twist, stiffness").
#include <string>

#include "iss/enum_words.hpp"

namespace iss {

enum class TorsionModel { ThinStrip, SaintVenant };
template <>
struct EnumWords<TorsionModel> {
  static constexpr const char* what = "torsion model";
  static constexpr std::array<std::pair<TorsionModel, const char*>, 2> words{
      {{TorsionModel::ThinStrip, "thin-strip"}, {TorsionModel::SaintVenant, "saint-venant"}}};
};

struct Material {
  double youngs_modulus = 8.0e9;  // E, Pa
  double poisson_ratio = 0.3;     // nu
  double width = 0.150;           // b, m: the panel's width, along m1
  double thickness = 0.006;       // t, m: along m2, the panel normal
  TorsionModel torsion = TorsionModel::ThinStrip;
};

struct SectionStiffness {
  double B1 = 0;    // E t b^3 / 12: bending within the panel plane (stiff axis), N m^2
  double B2 = 0;    // E b t^3 / 12: bending out of the panel plane (soft axis), N m^2
  double beta = 0;  // G J, N m^2
};

double shear_modulus(const Material& m);
// Torsion constant J: thin strip b t^3 / 3, or the Saint-Venant rectangle series' usual closed form.
double torsion_constant(const Material& m);
SectionStiffness rectangular_section(const Material& m);

}  // namespace iss
