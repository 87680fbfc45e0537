#include "hybridlearn/core/boundary_set.hpp"

#include <cmath>
#include <numbers>
#include <sstream>
#include <string>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/polytope.hpp"

namespace hybridlearn {
namespace {

std::string bname(int i) { return "boundary " + std::to_string(i + 1); }

// Right-hand side of A x <= b for the polytope at offsets h: b_i = h_i + d_i.centre.
Eigen::VectorXd rhs(const BoundarySet& b, const Eigen::VectorXd& h) { return h + b.normals * b.centre; }

}  // namespace

BoundarySet BoundarySet::regular_polygon(int eta, const Eigen::Vector2d& centre, double offset_min, double offset_max) {
  BoundarySet b;
  b.normals.resize(eta, 2);
  for (int i = 0; i < eta; ++i) {
    const double a = 2.0 * std::numbers::pi * i / eta;
    // Snap rounding residue (cos(pi/2) = 6e-17) to 0, so a controller along a boundary stays
    // tangential and is not taken for an inward one by condition (3).
    auto snap = [](double v) { return std::abs(v) < 1e-15 ? 0.0 : v; };
    b.normals(i, 0) = snap(std::cos(a));
    b.normals(i, 1) = snap(std::sin(a));
  }
  b.centre = centre;
  b.offset_min = Eigen::VectorXd::Constant(eta, offset_min);
  b.offset_max = Eigen::VectorXd::Constant(eta, offset_max);
  b.offsets = Eigen::VectorXd::Constant(eta, offset_max);
  return b;
}

AxisFace axis_face(const Eigen::MatrixXd& normals, int i) {
  int nz = 0, j0 = -1;
  for (int j = 0; j < normals.cols(); ++j)
    if (normals(i, j) != 0.0) {
      ++nz;
      j0 = j;
    }
  if (nz != 1 || std::abs(normals(i, j0)) != 1.0) return {};
  return {j0, normals(i, j0)};
}

BoundarySet BoundarySet::axis_aligned(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper, double min_fraction) {
  const int n = static_cast<int>(lower.size());
  BoundarySet b;
  b.normals = Eigen::MatrixXd::Zero(2 * n, n);
  b.centre = 0.5 * (lower + upper);
  b.offset_min.resize(2 * n);
  b.offset_max.resize(2 * n);
  for (int j = 0; j < n; ++j) {
    b.normals(2 * j, j) = 1.0;
    b.normals(2 * j + 1, j) = -1.0;
    const double half = 0.5 * (upper[j] - lower[j]);
    b.offset_max[2 * j] = b.offset_max[2 * j + 1] = half;
    b.offset_min[2 * j] = b.offset_min[2 * j + 1] = min_fraction * half;
  }
  b.offsets = b.offset_max;
  return b;
}

namespace {
// Axis-aligned sets (every normal +-e_j, every axis closed on both sides, as for the serpent):
// D-bar is a box, so the checks are closed-form, O(eta), instead of 2 n_I + 1 LPs. Returns false
// when the set is not one (the LPs then decide); throws as validate_boundaries does.
bool box_checked(const BoundarySet& b, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper, double width) {
  const int n = static_cast<int>(lower.size()), eta = b.size();
  Eigen::VectorXd hi_min = Eigen::VectorXd::Constant(n, INFINITY), lo_min = hi_min, hi_max = hi_min,
                  lo_max = hi_min;
  bool axis = true;
  for (int i = 0; i < eta && axis; ++i) {
    const AxisFace face = axis_face(b.normals, i);
    axis = face.axis >= 0;
    if (!axis) break;
    const int j0 = face.axis;
    auto& mn = face.sign > 0 ? hi_min : lo_min;
    auto& mx = face.sign > 0 ? hi_max : lo_max;
    mn[j0] = std::min(mn[j0], b.offset_min[i]);
    mx[j0] = std::min(mx[j0], b.offset_max[i]);
  }
  for (int j = 0; j < n && axis; ++j) axis = std::isfinite(hi_min[j]) && std::isfinite(lo_min[j]);
  if (axis) {
    for (int j = 0; j < n; ++j) {
      const std::string ax = "x_I[" + std::to_string(j + 1) + "]";
      if (!(hi_min[j] + lo_min[j] > 1e-12 * width))
        throw ValidationError("boundary set", "D-bar is empty at the smallest offsets: the boundaries on " + ax +
                                                  " leave no room between them");
      if (b.centre[j] + hi_max[j] > upper[j] + 1e-9 * width)
        throw ValidationError("boundary set", "at the largest offsets D-bar reaches +" + ax + " = " +
                                                  number_text(b.centre[j] + hi_max[j]) + ", outside the bounds [" +
                                                  number_text(lower[j]) + ", " + number_text(upper[j]) + "]");
      if (b.centre[j] - lo_max[j] < lower[j] - 1e-9 * width)
        throw ValidationError("boundary set", "at the largest offsets D-bar reaches -" + ax + " = " +
                                                  number_text(b.centre[j] - lo_max[j]) + ", outside the bounds [" +
                                                  number_text(lower[j]) + ", " + number_text(upper[j]) + "]");
    }
    return true;
  }
  return false;
}
}  // namespace

void validate_boundaries(const BoundarySet& b, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper) {
  const int n = static_cast<int>(lower.size());
  const int eta = b.size();
  if (b.normals.cols() != n)
    throw ValidationError("boundary set", "normals have " + std::to_string(b.normals.cols()) +
                                              " components, but n_I = " + std::to_string(n));
  if (b.centre.size() != n)
    throw ValidationError("boundary set", "centre has " + std::to_string(b.centre.size()) +
                                              " components, but n_I = " + std::to_string(n));
  if (b.offsets.size() != eta || b.offset_min.size() != eta || b.offset_max.size() != eta)
    throw ValidationError("boundary set", "offsets, offset_min and offset_max need eta = " + std::to_string(eta) +
                                              " entries each");
  if (eta < n + 1)
    throw ValidationError("boundary set", "eta = " + std::to_string(eta) + " boundaries, but n_I = " +
                                              std::to_string(n) + " needs at least n_I + 1 = " +
                                              std::to_string(n + 1) + " to enclose a polytope");
  for (int j = 0; j < n; ++j)
    if (!std::isfinite(b.centre[j])) throw ValidationError("boundary set", "centre is not finite");
  for (int i = 0; i < eta; ++i) {
    for (int j = 0; j < n; ++j)
      if (!std::isfinite(b.normals(i, j))) throw ValidationError(bname(i), "normal is not finite");
    if (!std::isfinite(b.offsets[i]) || !std::isfinite(b.offset_min[i]) || !std::isfinite(b.offset_max[i]))
      throw ValidationError(bname(i), "offset or its range is not finite");
    const double len = b.normals.row(i).norm();
    if (std::abs(len - 1.0) > 1e-9)
      throw ValidationError(bname(i), "normal has length " + number_text(len) + ", expected a unit normal");
    if (b.offset_min[i] > b.offset_max[i])
      throw ValidationError(bname(i), "offset range [" + number_text(b.offset_min[i]) + ", " + number_text(b.offset_max[i]) +
                                          "] is empty");
    if (b.offsets[i] < b.offset_min[i] || b.offsets[i] > b.offset_max[i])
      throw ValidationError(bname(i), "offset " + number_text(b.offsets[i]) + " lies outside its range [" +
                                          number_text(b.offset_min[i]) + ", " + number_text(b.offset_max[i]) + "]");
  }

  const double width = (upper - lower).maxCoeff();
  if (box_checked(b, lower, upper, width)) return;
  // D-bar = {x : A x < b} grows with every offset, so emptiness is checked at the smallest
  // offsets and containment in the box at the largest: then every offset in range is fine.
  if (!holds_ball(b.normals, rhs(b, b.offset_min), width, 1e-12 * width))
    throw ValidationError("boundary set", "D-bar is empty at the smallest offsets: no point lies strictly inside "
                                          "every boundary");
  const BoxExit exit = first_box_exit(b.normals, rhs(b, b.offset_max), lower, upper, 1e-9 * width);
  if (exit.axis >= 0) {
    const int j = exit.axis;
    const std::string axis = std::string(exit.sign > 0 ? "+" : "-") + "x_I[" + std::to_string(j + 1) + "]";
    if (exit.status == LpStatus::unbounded)
      throw ValidationError("boundary set", "D-bar is unbounded along " + axis +
                                                " (not a closed convex polytope: is a normal pointing into D-bar?)");
    if (exit.status != LpStatus::optimal) throw ValidationError("boundary set", "D-bar is empty at the largest offsets");
    throw ValidationError("boundary set", "at the largest offsets D-bar reaches " + axis + " = " + number_text(exit.reach) +
                                              ", outside the bounds [" + number_text(lower[j]) + ", " + number_text(upper[j]) + "]");
  }
  // A boundary cut off by the others (redundant) is allowed: with random initial offsets that is
  // common (eta = 8), and it becomes a face again as the others move out.
}

}  // namespace hybridlearn
