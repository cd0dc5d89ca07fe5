#pragma once
// A stage in edge-vector unknowns (docs/verdict.md, "Edge-vector unknowns"): the same strands,
// reference frames, energy and constraints as a ReferenceStageProblem, with each strand's edges
// e^j = x_{j+1} - x_j and angles theta^j as the variables instead of its vertices. Vertex 0 of every
// strand is clamped and is the strand's base point; a vertex is x_i = x_0 + sum_{j<i} e^j.
//
// Why: bending is a fourth-order operator in the vertices, so the reduced Hessian's condition number
// grows like n^4 (times B1/B2) and its soft modes are lost to rounding in double precision beyond a
// few thousand edges per strand; in edge vectors it is a second-order operator (~ n^2). Every
// energy term is computed from the edge vectors themselves (reference_rod.hpp).
//
// The constraints are the Bishop stage's rows, in its order, then one closure row triple per pair of
// consecutive clamped vertices a < b that are not neighbours: sum_{a<=j<b} e^j = x_b - x_a (the
// clamps between them are eliminated along with the edges they fix). Closure and overlap rows sum
// edges along a strand, so they have many entries; KktSystem eliminates such rows last.
#include <array>
#include <vector>

#include "iss/reference_rod.hpp"
#include "iss/stage_problem.hpp"

namespace iss {

class EdgeStageProblem final : public Problem {
 public:
  // Frames are taken at the Bishop stage's start point (t-hat = t, a-hat = u), where the angles equal
  // the Bishop ones. Throws std::invalid_argument when a strand's vertex 0 is not clamped or a vertex
  // is clamped in some of its coordinates only.
  explicit EdgeStageProblem(const StageProblem& bishop);

  int num_variables() const override { return num_vars_; }
  int num_constraints() const override { return rows_; }
  void start_point(std::span<double> x) const override;
  double energy(std::span<const double> x) override;
  void gradient(std::span<const double> x, std::span<double> g) override;
  void constraints(std::span<const double> x, std::span<double> c) override;
  const std::vector<SparsityEntry>& jacobian_structure() const override { return jac_structure_; }
  void jacobian_values(std::span<const double> x, std::span<double> values) override;
  bool has_hessian() const override { return true; }
  // The Bishop stage's units: edge vectors like positions (1/L), angles as they are, closure rows in
  // metres.
  bool scaling(double& objective, std::span<double> variables, std::span<double> constraints) const override;
  const std::vector<SparsityEntry>& hessian_structure() const override { return hess_structure_; }
  void hessian_values(std::span<const double> x, double obj_factor, std::span<const double> lambda,
                      std::span<double> values) override;
  bool gradient_term_magnitudes(std::span<const double> x, std::span<double> magnitudes) override;
  bool representation_rounding(std::span<const double> x, std::span<double> rounding) override;

  // The Bishop system vector with the same geometry (vertices and directors) as point x.
  std::vector<double> bishop_full_point(std::span<const double> x) const;
  // Point x of a Bishop system vector's geometry (vertices and directors), with this problem's frames.
  std::vector<double> point_from_bishop(std::span<const double> q_bishop) const;
  // Rows of the Bishop stage (the rest are closure rows).
  int bishop_rows() const { return bishop_rows_; }

 private:
  struct Strand {
    ReferenceRod rod;
    BishopRod bishop;
    int system_offset = 0;          // first DOF in the Bishop system vector
    Vec3 base = Vec3::Zero();       // x_0
    std::vector<int> edge_var;      // first of the 3 variables of e^j, or -1 when e^j is fixed
    std::vector<int> theta_var;     // variable of theta^j, or -1 when fixed
    std::vector<double> fixed;      // q_e with the fixed entries' values
  };
  struct Closure {
    int strand, first_edge, end_edge;  // edges first_edge .. end_edge - 1
    Vec3 target;
  };
  // Every strand's q_e at x, in per-thread buffers valid until the next call on this thread.
  const std::vector<std::vector<double>>& edge_forms(std::span<const double> x) const;
  // Calls the sink with every constraint row's value and, as `order` asks, its Jacobian and Hessian
  // entries, always in the same sequence (edge_stage_problem.cpp).
  template <class Sink>
  void constraint_pass(const std::vector<std::vector<double>>& qe, ConstraintOrder order, Sink& sink) const;
  template <class Sink>
  void energy_hessian_pass(const std::vector<std::vector<double>>& qe, Sink& sink) const;
  // energy_hessian_pass's calls with their entries only, no stencil evaluated.
  template <class Sink>
  void energy_structure_pass(Sink& sink) const;
  // The variables of vertex i's stencil (e^{i-1}, e^i, theta^{i-1}, theta^i), -1 where fixed.
  static std::array<int, 8> stencil_variables(const Strand& s, int i);

  std::vector<Strand> strands_;
  std::vector<ConstraintDescriptor> desc_;
  std::vector<Closure> closures_;
  std::vector<double> x_start_;
  // The Bishop stage's scales (scaling()), kept rather than the stage itself.
  bool has_scales_ = false;
  double objective_scale_ = 1, position_scale_ = 1;
  std::vector<double> bishop_row_scales_;
  int num_vars_ = 0, rows_ = 0, bishop_rows_ = 0;
  std::vector<SparsityEntry> jac_structure_, hess_structure_;
  std::vector<int> jac_call_slot_, hess_call_slot_;  // per call of the passes: value slot or -1
};

}  // namespace iss
