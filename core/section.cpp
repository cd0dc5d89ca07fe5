#include "iss/section.hpp"

namespace iss {

double shear_modulus(const Material& m) { return m.youngs_modulus / (2.0 * (1.0 + m.poisson_ratio)); }

double torsion_constant(const Material& m) {
  const double b = m.width, t = m.thickness;
  switch (m.torsion) {
    case TorsionModel::ThinStrip: return b * t * t * t / 3.0;
    case TorsionModel::SaintVenant: {
      const double r = t / b;
      return b * t * t * t * (1.0 / 3.0 - 0.21 * r * (1.0 - r * r * r * r / 12.0));
    }
  }
  return 0.0;
}

SectionStiffness rectangular_section(const Material& m) {
  const double E = m.youngs_modulus, b = m.width, t = m.thickness;
  return {E * t * b * b * b / 12.0, E * b * t * t * t / 12.0, shear_modulus(m) * torsion_constant(m)};
}


}  // namespace iss
