#pragma once
// A stage of the form-finding as an iss::Problem over a system of Bishop rods.
// Fixed degrees of freedom (clamped vertices, prescribed end angles) are eliminated from the
// variables: back-ends see only the free ones, so no solver spends effort on x_0 = x-bar_0.
#include <memory>
#include <vector>

#include "iss/constraints.hpp"
#include "iss/problem.hpp"

namespace iss {

class StageProblem final : public Problem {
 public:
  // q_fixed: a full system vector whose entries at fixed DOFs are the prescribed values; q_start:
  // the start point (its fixed entries are ignored). fixed[k] marks system DOF k as fixed.
  StageProblem(RodSystem system, std::vector<double> q_fixed, std::vector<double> q_start, std::vector<bool> fixed,
               ConstraintSet constraints);

  int num_variables() const override { return static_cast<int>(free_.size()); }
  int num_constraints() const override { return constraints_.rows(); }
  void start_point(std::span<double> x) const override;
  double energy(std::span<const double> x) override;
  void gradient(std::span<const double> x, std::span<double> g) override;
  void constraints(std::span<const double> x, std::span<double> c) override;
  const std::vector<SparsityEntry>& jacobian_structure() const override { return jac_structure_; }
  void jacobian_values(std::span<const double> x, std::span<double> values) override;

  // Unit-free numbers: positions and length constraints in units of L, the mean strand length,
  // energy in units of B/L (B the largest stiffness of any rod), angles as they are. A scene written
  // in millimetres is then, to rounding, the same problem as in metres, whatever its edge count.
  // (The mean rest edge length instead of L, which makes every Hessian block of order one, cost newton
  // 10-40 % more iterations on the case study's interlaced stage: measured.)
  bool scaling(double& objective, std::span<double> variables, std::span<double> constraints) const override;

  int num_energy_residuals() const override { return num_residuals_; }
  void energy_residuals(std::span<const double> x, std::span<double> r) override;
  // Built on first use: its rows are dense over the holonomy (O(n^2) entries per strand), which only
  // the least-squares back-ends need.
  const std::vector<SparsityEntry>& energy_residual_jacobian_structure() const override;
  void energy_residual_jacobian_values(std::span<const double> x, std::span<double> values) override;

  const RodSystem& system() const { return system_; }
  const ConstraintSet& constraint_set() const { return constraints_; }
  // The reduced-variable map every parametrisation of this stage shares: reduced index -> system DOF
  // (increasing), and system DOF -> reduced index or -1 for a fixed DOF.
  const std::vector<int>& free_dofs() const { return free_; }
  const std::vector<int>& reduced_index() const { return reduced_; }
  // Full system vector for reduced variables x.
  std::vector<double> full_point(std::span<const double> x) const;
  // Reduced variables of a full system vector.
  std::vector<double> reduced_point(std::span<const double> q) const;
  // Largest deviation of a full vector's fixed entries from their prescribed values (m or rad).
  double fixed_dof_deviation(std::span<const double> q) const;
  const std::vector<double>& fixed_values() const { return q_fixed_; }
  // Per-rod energies at x.
  std::vector<RodEnergy> rod_energies(std::span<const double> x);

 private:
  const SystemState& state(std::span<const double> x);
  RodSystem system_;
  std::vector<double> q_fixed_, q_start_;
  std::vector<bool> fixed_;
  std::vector<int> free_;       // reduced index -> system DOF
  std::vector<int> reduced_;    // system DOF -> reduced index or -1
  ConstraintSet constraints_;
  std::vector<SparsityEntry> jac_structure_;
  std::vector<int> jac_keep_;   // index into the full constraint structure for each kept entry
  std::vector<double> jac_full_;
  // Least-squares form of the energy (for Ceres).
  int num_residuals_ = 0;
  mutable std::vector<SparsityEntry> res_structure_;
  mutable bool res_structure_built_ = false;
  // Cache of the last evaluated point.
  std::vector<double> cached_x_;
  std::vector<double> q_;
  SystemState state_;
  bool cache_valid_ = false;
};

// Energy residuals of one rod: sqrt(B1/l) w1, sqrt(B2/l) w2 for every (vertex i, edge j in {i-1, i})
// and sqrt(2 beta / l) tau_i, so that 1/2 |r|^2 = E_bend + E_twist. Jacobian rows are dense over the
// vertices up to i + 1 (the Bishop holonomy), written into a dense row-major (rows x num_dofs) matrix.
int rod_residual_count(const BishopRod& rod);
void rod_residuals(const BishopRod& rod, const RodState& s, std::span<double> r);
void rod_residual_jacobian_dense(const BishopRod& rod, const RodState& s, std::vector<double>& J);

}  // namespace iss
