#include "hybridlearn/core/controller_set.hpp"

#include <gtest/gtest.h>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/core/problem.hpp"
#include "test_util.hpp"

namespace hybridlearn {

TEST(ControllerSet, ValidSetsAreTheInwardControllers) {
  const LearningProblem p = testing::square_problem();
  const ValidSets v = valid_controller_sets(*p.system, p.boundaries, p.controllers);
  // beta = 0: all; boundary 1 (normal +x): only -x (controller 3); boundary 2 (+y): only -y, ...
  for (int a = 0; a < 4; ++a) EXPECT_TRUE(v.valid(0, a));
  const int inward[4] = {2, 3, 0, 1};
  for (int i = 0; i < 4; ++i)
    for (int a = 0; a < 4; ++a) EXPECT_EQ(v.valid(i + 1, a), a == inward[i]) << "boundary " << i + 1 << " ctl " << a;
  EXPECT_EQ(v.count(1), 1);
}

TEST(ControllerSet, ConditionThreeViolationNamesTheBoundary) {
  LearningProblem p = testing::square_problem();
  p.controllers.inputs.row(1) = Eigen::RowVector2d(1, 0);  // no controller moves -y any more...
  p.controllers.inputs.row(3) = Eigen::RowVector2d(0.5, 0);  // ...so boundary 2 (normal +y) has none
  try {
    valid_controller_sets(*p.system, p.boundaries, p.controllers);
    FAIL() << "expected a ValidationError";
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "boundary 2");
    EXPECT_NE(std::string(e.what()).find("condition (3)"), std::string::npos);
  }
}

TEST(ControllerSet, TangentialControllerIsNotValid) {
  // d . u = 0 slides along the boundary: condition (3) needs strictly < 0.
  LearningProblem p = testing::square_problem();
  const ValidSets v = valid_controller_sets(*p.system, p.boundaries, p.controllers);
  EXPECT_FALSE(v.valid(1, 1));  // boundary +x, controller +y: tangential
}

TEST(ControllerSet, WrongInputDimension) {
  LearningProblem p = testing::square_problem();
  p.controllers.inputs = Eigen::MatrixXd::Ones(4, 3);
  EXPECT_THROW(valid_controller_sets(*p.system, p.boundaries, p.controllers), ValidationError);
}

TEST(ControllerSet, NonFiniteInputNamesTheController) {
  LearningProblem p = testing::square_problem();
  p.controllers.inputs(2, 1) = std::nan("");
  try {
    valid_controller_sets(*p.system, p.boundaries, p.controllers);
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "controller 3");
  }
}

TEST(Problem, InitialStateMustBeInside) {
  LearningProblem p = testing::square_problem(0.5);
  p.initial_state = Eigen::Vector3d(0.7, 0, 0);
  try {
    validate_problem(p);
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_EQ(e.culprit(), "initial state");
    EXPECT_NE(std::string(e.what()).find("boundary 1"), std::string::npos);
  }
  p.initial_state = Eigen::Vector3d(0, 0, std::nan(""));
  EXPECT_THROW(validate_problem(p), ValidationError);
}

}  // namespace hybridlearn
