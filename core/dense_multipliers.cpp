#include "iss/dense_multipliers.hpp"

#include <vector>

namespace iss {

DenseMultipliers dense_multipliers(Problem& p, std::span<const double> x) {
  const int n = p.num_variables(), m = p.num_constraints();
  DenseMultipliers d;
  d.gradient.resize(n);
  p.gradient(x, std::span<double>(d.gradient.data(), static_cast<size_t>(n)));
  d.jacobian = Eigen::MatrixXd::Zero(m, n);
  const auto& js = p.jacobian_structure();
  std::vector<double> v(js.size());
  p.jacobian_values(x, v);
  for (size_t e = 0; e < js.size(); ++e) d.jacobian(js[e].row, js[e].col) += v[e];
  if (m > 0) {
    d.jacobian_transpose_qr.compute(d.jacobian.transpose());
    d.lambda = d.jacobian_transpose_qr.solve(-d.gradient);
  }
  return d;
}

}  // namespace iss
