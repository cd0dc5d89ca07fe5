#pragma once
// A stage in the second parametrisation (reference frames transported in time, reference_rod.hpp):
// the same free variables, fixed values and constraints as a Bishop StageProblem, with an exact,
// sparse Hessian of the Lagrangian. Its frames are taken at the stage's start point, where its angles
// equal the Bishop ones, and stay fixed for the whole solve: every back-end sees one smooth function.
#include <unordered_map>

#include "iss/reference_rod.hpp"
#include "iss/stage_problem.hpp"

namespace iss {

class ReferenceStageProblem final : public Problem {
 public:
  explicit ReferenceStageProblem(const StageProblem& bishop);

  int num_variables() const override { return static_cast<int>(free_.size()); }
  int num_constraints() const override { return rows_; }
  void start_point(std::span<double> x) const override;
  double energy(std::span<const double> x) override;
  void gradient(std::span<const double> x, std::span<double> g) override;
  void constraints(std::span<const double> x, std::span<double> c) override;
  const std::vector<SparsityEntry>& jacobian_structure() const override { return jac_structure_; }
  void jacobian_values(std::span<const double> x, std::span<double> values) override;
  bool has_hessian() const override { return true; }
  // The Bishop stage's: the same variables, constraints and units.
  bool scaling(double& objective, std::span<double> variables, std::span<double> constraints) const override;
  const std::vector<SparsityEntry>& hessian_structure() const override { return hess_structure_; }
  void hessian_values(std::span<const double> x, double obj_factor, std::span<const double> lambda,
                      std::span<double> values) override;

  bool gradient_term_magnitudes(std::span<const double> x, std::span<double> magnitudes) override;
  bool representation_rounding(std::span<const double> x, std::span<double> rounding) override;

  // The Bishop system vector with the same geometry (vertices and directors) as reduced point x.
  std::vector<double> bishop_full_point(std::span<const double> x) const;
  const std::vector<ReferenceRod>& rods() const { return rods_; }

 private:
  std::vector<double> full(std::span<const double> x) const;
  // The same in a per-thread buffer, valid until the next call on this thread.
  const std::vector<double>& full_buffer(std::span<const double> x) const;
  std::span<const double> rod_q(const std::vector<double>& q, int r) const {
    return std::span<const double>(q).subspan(offset_[r], rods_[r].num_dofs());
  }
  // Calls f(k, local constraint k at q) for every constraint, computed to the given order.
  template <class F>
  void for_each_constraint(const std::vector<double>& q, ConstraintOrder order, F&& f) const;

  std::vector<ReferenceRod> rods_;
  std::vector<BishopRod> bishop_rods_;
  std::vector<int> offset_;
  std::vector<ConstraintDescriptor> desc_;
  std::vector<double> q_fixed_, q_start_;
  std::vector<int> free_, reduced_;
  int rows_ = 0;
  std::vector<SparsityEntry> jac_structure_, hess_structure_;
  std::vector<int> jac_slot_;   // per constraint, per row, per local dof: index into values or -1
  std::vector<int> hess_energy_slot_;  // per rod structure entry: index into values or -1
  std::vector<int> hess_con_slot_;     // per constraint, per row, per local pair (a >= b): index or -1
  // The Bishop stage's scales (scaling()), kept rather than the stage itself.
  bool has_scales_ = false;
  double objective_scale_ = 1;
  std::vector<double> variable_scales_, constraint_scales_;
};

}  // namespace iss
