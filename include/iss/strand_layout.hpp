#pragma once
// The DOF layout every parametrisation of a strand with vertex unknowns shares (docs/model.md):
// one flat vector q = [x_0 ... x_n (3 each, metres), theta^0 ... theta^{n-1} (radians)].
namespace iss {

class StrandLayout {
 public:
  explicit StrandLayout(int edges) : n_(edges) {}
  int edges() const { return n_; }
  int num_vertices() const { return n_ + 1; }
  int num_dofs() const { return 3 * (n_ + 1) + n_; }
  static int vertex_dof(int i) { return 3 * i; }
  int theta_dof(int j) const { return 3 * (n_ + 1) + j; }

 private:
  int n_;
};

}  // namespace iss
