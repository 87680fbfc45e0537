#pragma once
// Systems defined in Python (docs/python.md, "A system in Python"): an object with dimensions,
// bounds, a batched flow f(x, u, params) -> dx over (rows, lanes) numpy views of the batch's
// structure-of-arrays rows, a problem(seed) giving its controllers and boundaries, and optionally
// a closed-form segment. register_python_system() wraps it as a HybridSystem and adds it to the
// registry, so train(), sweep() and the CLI's sweep configs in this process can name it.
#include <pybind11/pybind11.h>

#include "hybridlearn/core/problem.hpp"

namespace hybridlearn::python {

// Registers `system` (a hybridlearn.System or any object with its attributes); ValueError or
// TypeError naming the attribute when one is missing or bad.
void register_python_system(const pybind11::object& system, bool replace);

// A problem as the dict a Python system's problem(seed) returns, and back (ValueError naming
// the entry when one is missing or of the wrong shape).
pybind11::dict problem_to_dict(const LearningProblem& p);
LearningProblem problem_from_dict(const pybind11::handle& d, std::shared_ptr<const HybridSystem> system);

// The Python code of the base class hybridlearn.System, run into the module at import.
extern const char* const kSystemClassSource;

}  // namespace hybridlearn::python
