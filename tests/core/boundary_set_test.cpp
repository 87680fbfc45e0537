#include "hybridlearn/core/boundary_set.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "hybridlearn/base/error.hpp"

namespace hybridlearn {
namespace {

const Eigen::Vector2d kLo(-1, -1), kHi(1, 1);

BoundarySet square(double h = 0.5) {
  BoundarySet b = BoundarySet::regular_polygon(4, Eigen::Vector2d::Zero(), 0.05, 1.0);
  b.offsets.setConstant(h);
  return b;
}

// Runs validation and returns the error message ("" when valid).
std::string error_of(const BoundarySet& b, const Eigen::VectorXd& lo = kLo, const Eigen::VectorXd& hi = kHi) {
  try {
    validate_boundaries(b, lo, hi);
  } catch (const ValidationError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(BoundarySet, RegularPolygonNormalsAtTheRightAngles) {
  const BoundarySet b = BoundarySet::regular_polygon(8, Eigen::Vector2d::Zero(), 0.05, 1.0);
  for (int i = 0; i < 8; ++i) {
    EXPECT_NEAR(b.normals(i, 0), std::cos(i * std::numbers::pi / 4), 1e-15);
    EXPECT_NEAR(b.normals(i, 1), std::sin(i * std::numbers::pi / 4), 1e-15);
  }
}

TEST(BoundarySet, ValidSetsPass) {
  EXPECT_EQ(error_of(square()), "");
  EXPECT_EQ(error_of(BoundarySet::regular_polygon(8, Eigen::Vector2d::Zero(), 0.05, 1.0)), "");
  const Eigen::VectorXd lo = Eigen::VectorXd::Constant(15, -std::numbers::pi), hi = -lo;
  EXPECT_EQ(error_of(BoundarySet::axis_aligned(lo, hi, 0.05), lo, hi), "");
}

TEST(BoundarySet, TooFewBoundaries) {
  BoundarySet b;
  b.normals.resize(2, 2);
  b.normals << 1, 0, 0, 1;
  b.centre = Eigen::Vector2d::Zero();
  b.offsets = b.offset_min = b.offset_max = Eigen::Vector2d(0.5, 0.5);
  EXPECT_NE(error_of(b).find("needs at least n_I + 1 = 3"), std::string::npos) << error_of(b);
}

TEST(BoundarySet, NonUnitNormalNamesTheBoundary) {
  BoundarySet b = square();
  b.normals.row(2) *= 0.5;
  EXPECT_NE(error_of(b).find("boundary 3: normal has length 0.5"), std::string::npos) << error_of(b);
}

TEST(BoundarySet, NonFiniteNumbers) {
  BoundarySet b = square();
  b.normals(1, 0) = std::nan("");
  EXPECT_NE(error_of(b).find("boundary 2: normal is not finite"), std::string::npos);
  b = square();
  b.offsets[3] = INFINITY;
  EXPECT_NE(error_of(b).find("boundary 4"), std::string::npos);
}

TEST(BoundarySet, DimensionMismatch) {
  BoundarySet b = square();
  const Eigen::Vector3d lo(-1, -1, -1), hi(1, 1, 1);
  EXPECT_NE(error_of(b, lo, hi).find("but n_I = 3"), std::string::npos);
}

TEST(BoundarySet, FlippedNormalIsNotAClosedPolytope) {
  // Boundary 1's normal points into D-bar: the set is open towards +x.
  BoundarySet b = square();
  b.normals.row(0) = Eigen::RowVector2d(-1, 0);
  EXPECT_NE(error_of(b).find("unbounded along +x_I[1]"), std::string::npos) << error_of(b);
}

TEST(BoundarySet, EmptyInterior) {
  // Offsets measured from a centre outside the box's overlap: x <= -0.5 and -x <= -0.5 has no point.
  BoundarySet b = square();
  b.centre = Eigen::Vector2d(0, 0);
  b.offset_min.setConstant(-0.5);
  b.offsets.setConstant(-0.5);
  b.offset_max.setConstant(1.0);
  EXPECT_NE(error_of(b).find("D-bar is empty"), std::string::npos) << error_of(b);
}

TEST(BoundarySet, OutsideTheBoundsAtLargestOffsets) {
  BoundarySet b = square();
  b.offset_max[1] = 1.5;  // the top boundary may move out to y = 1.5 > 1
  EXPECT_NE(error_of(b).find("+x_I[2] = 1.5, outside the bounds"), std::string::npos) << error_of(b);
}

TEST(BoundarySet, OffsetOutsideItsRange) {
  BoundarySet b = square();
  b.offsets[0] = 0.01;
  EXPECT_NE(error_of(b).find("boundary 1: offset 0.01 lies outside its range"), std::string::npos) << error_of(b);
}

}  // namespace hybridlearn
