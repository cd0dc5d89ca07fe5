#pragma once
// Stage I of one strand in the variables it needs: the planar elastica.
//
// Stage I (stages.hpp) keeps each strand in its vertical plane (normal n0) with its width horizontal
// and no twist: at its minimum every vertex lies in that plane and every angle theta is 0, so the
// Bishop frame is u^j = n0 throughout, m1 = n0, and only the soft bending stiffness B2 acts. In
// in-plane coordinates x_i = x_start + p_i c + h_i w (c the chord direction, w = c x n0, upwards)
// the stage is
//   minimise  sum_{i=1}^{n-1} (B2 / l-bar) kappa_i^2,  kappa_i = 2 (e^{i-1} x e^i) / (e-bar^2 + e^{i-1} . e^i)
//   subject to  |e^j| - e-bar = 0,  j = 0 ... n-1,
// over the 2 (n - 1) coordinates (p_i, h_i) of the interior vertices (vertices 0 and n are the
// supports), with n constraints: no lateral coordinates, no angles, no plane or end-frame rows. The
// energy is the Bishop energy of the planar shape exactly (rod.hpp: w1 = 0, w2 = -kb . n0). Every
// term couples three consecutive vertices, so the Hessian of the Lagrangian is banded (bandwidth 6).
// (Turning angles would also remove the length rows, but make the two end-position constraints
// depend on every angle: the KKT matrix would be dense under newton's constraint-first elimination.)
//
// bishop_point() maps a point back to the strand's Bishop DOFs (3D vertices, all angles 0), the
// shape whose verdict is computed as for every other stage I (pipeline.cpp), and which `iss check`
// re-assesses unchanged.
#include <span>
#include <vector>

#include "iss/problem.hpp"
#include "iss/rod.hpp"
#include "iss/scene.hpp"

namespace iss {

class PlanarElasticaProblem final : public Problem {
 public:
  // q_start: the strand's Bishop start (elastica_start, perhaps perturbed); its vertices are
  // projected onto the strand's plane.
  PlanarElasticaProblem(const StrandSpec& spec, const BishopRod& rod, std::span<const double> q_start);

  int num_variables() const override { return 2 * (n_ - 1); }
  int num_constraints() const override { return n_; }
  void start_point(std::span<double> x) const override;
  double energy(std::span<const double> x) override;
  void gradient(std::span<const double> x, std::span<double> g) override;
  void constraints(std::span<const double> x, std::span<double> c) override;
  const std::vector<SparsityEntry>& jacobian_structure() const override { return jac_structure_; }
  void jacobian_values(std::span<const double> x, std::span<double> values) override;
  bool has_hessian() const override { return true; }
  const std::vector<SparsityEntry>& hessian_structure() const override { return hess_structure_; }
  void hessian_values(std::span<const double> x, double obj_factor, std::span<const double> lambda,
                      std::span<double> values) override;
  // The 3D stage's scales (StageProblem::scaling): positions and lengths in units of the strand
  // length L, energy in units of B / L with B the section's largest stiffness (not B2, the only one
  // in this energy): the same numbers in metres and in millimetres, and the same numbers as the full
  // stage I, so a back-end with absolute constants (NLopt AUGLAG's start penalty of 10) sees the
  // same problem in both forms.
  bool scaling(double& objective, std::span<double> variables, std::span<double> constraints) const override;

  // Least-squares form: r_i = sqrt(2 B2 / l-bar) kappa_i, so that 1/2 |r|^2 is the energy.
  int num_energy_residuals() const override { return n_ - 1; }
  void energy_residuals(std::span<const double> x, std::span<double> r) override;
  const std::vector<SparsityEntry>& energy_residual_jacobian_structure() const override { return res_structure_; }
  void energy_residual_jacobian_values(std::span<const double> x, std::span<double> values) override;

  // The strand's Bishop DOFs (rod.hpp order) for in-plane point x: vertices in 3D, every angle 0.
  std::vector<double> bishop_point(std::span<const double> x) const;
  // In-plane coordinates of a 3D point (its component along n0 dropped).
  void plane_coordinates(const Vec3& point, double& p, double& h) const;

 private:
  // Vertex i in the plane (supports included).
  void vertex(std::span<const double> x, int i, double& p, double& h) const;
  // Variable index of coordinate k (0: p, 1: h) of vertex i, or -1 for a support.
  int var(int i, int k) const { return i <= 0 || i >= n_ ? -1 : 2 * (i - 1) + k; }

  int n_;
  double eb_, stiffness_over_lbar_, length_;
  double energy_unit_stiffness_;
  Vec3 origin_, c_, w_, end_;
  double end_p_, end_h_;
  std::vector<double> x_start_;
  std::vector<SparsityEntry> jac_structure_, hess_structure_, res_structure_;
  // Hessian slots: for the energy stencil of vertex i (vertices i-1, i, i+1: local dofs 0..5) and
  // the constraint of edge j (vertices j, j+1: local dofs 0..3), slot of each local pair (a, b), or -1.
  std::vector<std::vector<int>> energy_slot_, constraint_slot_;
};

}  // namespace iss
