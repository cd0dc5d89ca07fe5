#pragma once
// The least-squares multipliers of a problem at a point, dense: lambda minimising |g + A^T lambda|,
// g the energy's gradient and A the constraint Jacobian (the multipliers at which the verdict
// measures its KKT residual, verdict.hpp). What the second-order check (stability.hpp) and the
// internal forces (docs/python.md) both start from; dense, so meant for stages of up to a few
// thousand unknowns.
#include <Eigen/Dense>
#include <span>

#include "iss/problem.hpp"

namespace iss {

struct DenseMultipliers {
  Eigen::VectorXd gradient;  // g, n entries
  Eigen::MatrixXd jacobian;  // A, m x n (entries the structure lists twice are summed)
  // Of A^T (n x m): its rank, and in its Q the null space of A. Not computed when m = 0.
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> jacobian_transpose_qr;
  Eigen::VectorXd lambda;  // m entries (none when m = 0)
};

DenseMultipliers dense_multipliers(Problem& problem, std::span<const double> x);

}  // namespace iss
