#pragma once
// Constraints on a system of Bishop rods, each a block of rows with a fixed Jacobian sparsity.
// Columns index the system's full DOF vector: the strands' q vectors one after another.
#include <memory>
#include <string>
#include <vector>

#include "iss/problem.hpp"
#include "iss/rod.hpp"

namespace iss {

struct RodSystem {
  std::vector<BishopRod> rods;
  std::vector<int> offset;  // first DOF of each rod in the system vector
  int num_dofs = 0;
  void add(const BishopRod& rod) {
    rods.push_back(rod);
    offset.push_back(num_dofs);
    num_dofs += rod.num_dofs();
  }
};

struct SystemState {
  std::vector<RodState> rods;
};
void evaluate_state(const RodSystem& sys, std::span<const double> q, SystemState& s);

enum class ConstraintUnit { Metre, Radian };

// What a constraint block is, independent of the parametrisation, so that another parametrisation
// (reference_rod.hpp) can build the same constraint from it.
enum class ConstraintKind {
  EdgeLength,
  FixedVertex,
  Plane,
  EndFrameAlignment,
  OverlapPaper,
  OverlapVector,
  InterpolatedOverlapPaper,
  InterpolatedOverlapVector
};
struct ConstraintDescriptor {
  ConstraintKind kind;
  int rod = 0;
  int index = 0;         // edge (length, plane, alignment) or vertex (fixed vertex)
  double value = 0;      // rest length
  Vec3 vector = Vec3::Zero();  // plane normal, target director or fixed position
  int bottom_rod = 0, top_vertex = 0, bottom_vertex = 0;  // overlaps (rod = top rod)
  double offset = 0;
  double top_sigma = 0, bottom_sigma = 0;  // interpolated overlaps: material coordinates (overlap_kernels.hpp)
};

class ConstraintBlock {
 public:
  virtual ~ConstraintBlock() = default;
  virtual int rows() const = 0;
  virtual std::string kind() const = 0;
  virtual ConstraintUnit unit() const { return ConstraintUnit::Metre; }
  virtual ConstraintDescriptor describe() const = 0;
  // (row within the block, system DOF): fixed, independent of the point.
  virtual std::vector<SparsityEntry> structure(const RodSystem& sys) const = 0;
  virtual void evaluate(const RodSystem& sys, const SystemState& s, std::span<double> c) const = 0;
  // Jacobian values in the order of structure().
  virtual void jacobian(const RodSystem& sys, const SystemState& s, std::span<double> values) const = 0;
};

// |e^j| - e-bar = 0 (metres; the paper squares it, which changes units, not the solution set).
std::unique_ptr<ConstraintBlock> edge_length_constraint(int rod, int edge, double rest_length);
// x_i - target = 0 (3 rows).
std::unique_ptr<ConstraintBlock> fixed_vertex_constraint(int rod, int vertex, const Vec3& target);
// n . (x_{j+1} - x_j) = 0: edge j stays in the plane with normal n.
std::unique_ptr<ConstraintBlock> plane_constraint(int rod, int edge, const Vec3& normal);
// The physical director m1 of edge j equals the unit target d (perpendicular to the edge):
// 2 (t^j x d) . m1^j / (1 + d . m1^j) = 2 tan(phi / 2) = 0, phi the angle from d to m1^j. Radians to
// first order. The sine alone would also vanish at m1 = -d, so a twist of 180 degrees would be
// indistinguishable from none. In the Bishop
// parametrisation m1^j depends on theta^j and, through the holonomy, on every vertex up to x_{j+1}.
std::unique_ptr<ConstraintBlock> end_frame_alignment_constraint(int rod, int edge, const Vec3& target);

// Overlap "strand a over strand c": vertex j of a and vertex l of c kept at offset d along the
// panel normal m2 of a's edge min(j, n-1).
struct OverlapSpec {
  int top_rod, top_vertex, bottom_rod, bottom_vertex;
  double offset;
};
// Paper form: (|D|^2 - d^2) / (2 d) = 0 and D . m2 - d = 0, D = x_j^a - x_l^c. The first equation is
// the paper's divided by 2d so that it reads in metres. Rank-deficient at its solution (docs/model.md).
std::unique_ptr<ConstraintBlock> overlap_paper_constraint(const OverlapSpec& o);
// Regular form: D - d m2 = 0 (3 rows).
std::unique_ptr<ConstraintBlock> overlap_vector_constraint(const OverlapSpec& o);

// Overlap "strand a over strand c" at material points (the interpolated crossing rule,
// overlap_kernels.hpp): a's point at coordinate top_sigma kept at offset d from c's at bottom_sigma
// along a's panel normal interpolated there. Each must lie within [1/2, n - 1/2].
struct InterpolatedOverlapSpec {
  int top_rod;
  double top_sigma;
  int bottom_rod;
  double bottom_sigma;
  double offset;
};
std::unique_ptr<ConstraintBlock> interpolated_overlap_vector_constraint(const InterpolatedOverlapSpec& o);
std::unique_ptr<ConstraintBlock> interpolated_overlap_paper_constraint(const InterpolatedOverlapSpec& o);

// All constraint blocks of a problem, stacked.
class ConstraintSet {
 public:
  void add(std::unique_ptr<ConstraintBlock> b);
  void finalize(const RodSystem& sys);  // builds the structure; call once after the last add
  int rows() const { return rows_; }
  const std::vector<SparsityEntry>& structure() const { return structure_; }
  void evaluate(const RodSystem& sys, const SystemState& s, std::span<double> c) const;
  void jacobian(const RodSystem& sys, const SystemState& s, std::span<double> values) const;
  const std::vector<std::unique_ptr<ConstraintBlock>>& blocks() const { return blocks_; }
  // Which block each row belongs to.
  const std::vector<int>& row_block() const { return row_block_; }

 private:
  std::vector<std::unique_ptr<ConstraintBlock>> blocks_;
  std::vector<int> row_offset_, nnz_offset_, row_block_;
  std::vector<SparsityEntry> structure_;
  int rows_ = 0;
};

}  // namespace iss
