#include "py_system.hpp"

#include <pybind11/numpy.h>

#include <cstdint>
#include <memory>
#include <string>

#include "hybridlearn/base/error.hpp"
#include "hybridlearn/systems/registry.hpp"

namespace py = pybind11;

namespace hybridlearn::python {

const char* const kSystemClassSource = R"(
class System:
    """A hybrid system defined in Python (docs/python.md, "A system in Python").

    Subclass it, set the dimensions and bounds, define flow() and problem(), then
    hybridlearn.register_system(MySystem()). Every array a method sees is a read-only view of
    the batch's rows, shape (rows, lanes): copy it to keep it past the call.

      name                   str, how train(system=...) and sweep configs name it
      n_internal, n_external dimensions of x_I (the learner's state) and x_E
      n_input                dimension of u (a controller's constant input)
      n_params = 0           per-lane parameter rows (the problem's 'params')
      lower, upper           (n_internal,) the box x_I must stay in
      internal_rate_is_input True when dx_I/dt = u (exact crossing times)
      integrator = 'dopri'   the default integrator: 'dopri', 'cvode' or 'analytic' (needs segment)
      references = ()        (name, rate) pairs the results' pct_reference is measured against

      flow(x, u, params) -> dx   x (n_ode, lanes) with n_ode = n_internal + n_external + 1: rows
                                 x_I, x_E, then r, the reward accumulator (dr/dt = reward rate);
                                 u (n_input, lanes); params (n_params, lanes) or None; returns
                                 dx of x's shape. One call per right-hand side for the batch.
      problem(seed) -> dict      one learner's world: 'controllers' (k, n_input), 'normals'
                                 (eta, n_internal) unit rows, 'offsets' (eta,), and optionally
                                 'centre' (n_internal,; default the box centre), 'offset_min'
                                 and 'offset_max' (eta,; default: the boundaries stay at
                                 'offsets'), 'initial_state' (n_internal + n_external,; default
                                 0), 'params' (n_params,). hybridlearn.problem() returns one.
      segment(x0, u, params, tau) -> x1   optional closed form under a constant u: the state
                                 after tau (lanes,) for the 'analytic' integrator.
    """
    name = None
    n_internal = None
    n_external = None
    n_input = None
    n_params = 0
    lower = None
    upper = None
    internal_rate_is_input = False
    integrator = "dopri"
    references = ()
    doc = "a system defined in Python"
    segment = None

    def flow(self, x, u, params):
        raise NotImplementedError("flow(x, u, params) -> dx")

    def problem(self, seed):
        raise NotImplementedError("problem(seed) -> dict")
)";

namespace {

// The Python objects a system calls. Released with the GIL held; at interpreter exit (the
// registry is a static, destroyed after Python) they are leaked rather than touched.
struct Callables {
  py::object system, flow, segment, problem;
  ~Callables() {
    if (!Py_IsInitialized()) {
      for (py::object* o : {&system, &flow, &segment, &problem}) o->release();
      return;
    }
    py::gil_scoped_acquire gil;
    system = flow = segment = problem = py::object();
  }
};

// The GIL for a callback on a C++ worker thread. The thread's Python thread state is kept after
// the first call (inc_ref), so later calls only take the lock: creating and deleting a thread
// state at every right-hand side made a call cost ~30 us more than the Python it runs.
class CallbackGil {
 public:
  CallbackGil() {
    thread_local bool kept = false;
    if (!kept) {
      gil_.inc_ref();
      kept = true;
    }
  }

 private:
  py::gil_scoped_acquire gil_;
};

// A read-only (rows, lanes) view of rows of `stride` doubles: no copy.
py::array rows_view(const double* p, int rows, int lanes, int stride) {
  const auto s = static_cast<py::ssize_t>(sizeof(double));
  py::array a(py::dtype::of<double>(), {rows, lanes}, {stride * s, s}, p, py::none());
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

// What a callback returned, into rows of `stride` doubles; ValueError naming it on a bad shape.
void copy_rows(const py::object& r, int rows, int lanes, int stride, double* out, const std::string& what) {
  auto a = py::array_t<double, py::array::forcecast>::ensure(r);
  if (!a) throw py::type_error(what + " returned " + std::string(py::str(r.get_type().attr("__name__"))) + ", expected a numpy array");
  if (a.ndim() != 2 || a.shape(0) != rows || a.shape(1) != lanes)
    throw py::value_error(what + " returned an array of shape " + std::string(py::str(py::tuple(a.attr("shape")))) +
                          ", expected (" + std::to_string(rows) + ", " + std::to_string(lanes) + ")");
  const auto v = a.unchecked<2>();
  for (int i = 0; i < rows; ++i)
    for (int l = 0; l < lanes; ++l) out[static_cast<std::ptrdiff_t>(i) * stride + l] = v(i, l);
}

class PythonSystem final : public HybridSystem {
 public:
  struct Shape {
    std::string name;
    int n_internal, n_external, n_input, n_params;
    Eigen::VectorXd lower, upper;
    bool rate_is_input;
    std::vector<ReferenceRate> references;
  };
  PythonSystem(Shape s, std::shared_ptr<Callables> c)
      : HybridSystem(s.n_internal, s.n_external, s.n_input, s.lower, s.upper), s_(std::move(s)), c_(std::move(c)) {}

  std::string_view name() const override { return s_.name; }
  int n_params() const override { return s_.n_params; }
  bool internal_rate_is_input() const override { return s_.rate_is_input; }
  bool has_closed_form() const override { return static_cast<bool>(c_->segment); }
  std::vector<ReferenceRate> references() const override { return s_.references; }

  void flow(int lanes, int stride, const double* x, const double* u, const double* params, double* dx) const override {
    CallbackGil gil;
    const py::object r = c_->flow(rows_view(x, n_ode(), lanes, stride), rows_view(u, n_input(), lanes, stride),
                                  params ? py::object(rows_view(params, s_.n_params, lanes, stride)) : py::none());
    copy_rows(r, n_ode(), lanes, stride, dx, s_.name + ".flow");
  }

  void closed_form(int lanes, int stride, const double* x0, const double* u, const double* params, const double* tau,
                   double* x1) const override {
    CallbackGil gil;
    const py::object r = c_->segment(rows_view(x0, n_ode(), lanes, stride), rows_view(u, n_input(), lanes, stride),
                                     params ? py::object(rows_view(params, s_.n_params, lanes, stride)) : py::none(),
                                     py::array_t<double>(lanes, tau));
    copy_rows(r, n_ode(), lanes, stride, x1, s_.name + ".segment");
  }

  LearningProblem problem(std::uint64_t seed, const std::shared_ptr<const PythonSystem>& self) const {
    py::gil_scoped_acquire gil;
    const py::object d = py::isinstance<py::dict>(c_->problem) ? c_->problem : c_->problem(py::int_(seed));
    return problem_from_dict(d, self);
  }

 private:
  Shape s_;
  std::shared_ptr<Callables> c_;
};

py::object attr(const py::object& o, const char* name, bool required = true) {
  py::object v = py::getattr(o, name, py::none());
  if (required && v.is_none()) throw py::value_error(std::string("register_system: the system has no '") + name + "'");
  return v;
}

int count_attr(const py::object& o, const char* name, int min) {
  const py::object v = attr(o, name);
  if (py::isinstance<py::bool_>(v) || !py::isinstance<py::int_>(v))
    throw py::type_error(std::string("register_system: ") + name + " must be an integer");
  const long long n = v.cast<long long>();
  if (n < min || n > 100000) throw py::value_error(std::string("register_system: ") + name + " must be in [" + std::to_string(min) + ", 100000], got " + std::to_string(n));
  return static_cast<int>(n);
}

// A float vector of length n from entry `key` of a problem dict or an attribute.
Eigen::VectorXd vector_of(const py::handle& v, Eigen::Index n, const std::string& key) {
  auto a = py::array_t<double, py::array::forcecast>::ensure(v);
  if (!a || a.ndim() != 1 || a.shape(0) != n)
    throw py::value_error(key + ": expected " + std::to_string(n) + " numbers");
  Eigen::VectorXd out(n);
  for (Eigen::Index i = 0; i < n; ++i) out[i] = a.at(i);
  return out;
}

Eigen::MatrixXd matrix_of(const py::handle& v, Eigen::Index cols, const std::string& key) {
  auto a = py::array_t<double, py::array::forcecast>::ensure(v);
  if (!a || a.ndim() != 2 || a.shape(1) != cols || a.shape(0) < 1)
    throw py::value_error(key + ": expected an array of shape (rows, " + std::to_string(cols) + ")");
  Eigen::MatrixXd out(a.shape(0), cols);
  for (Eigen::Index i = 0; i < out.rows(); ++i)
    for (Eigen::Index j = 0; j < cols; ++j) out(i, j) = a.at(i, j);
  return out;
}

PythonSystem::Shape shape_of(const py::object& o) {
  PythonSystem::Shape s;
  s.name = py::str(attr(o, "name"));
  s.n_internal = count_attr(o, "n_internal", 1);
  s.n_external = count_attr(o, "n_external", 0);
  s.n_input = count_attr(o, "n_input", 1);
  s.n_params = py::getattr(o, "n_params", py::int_(0)).is_none() ? 0 : count_attr(o, "n_params", 0);
  s.lower = vector_of(attr(o, "lower"), s.n_internal, "lower");
  s.upper = vector_of(attr(o, "upper"), s.n_internal, "upper");
  for (Eigen::Index i = 0; i < s.n_internal; ++i)
    if (!(s.lower[i] < s.upper[i])) throw py::value_error("register_system: lower[" + std::to_string(i) + "] must be below upper");
  s.rate_is_input = py::getattr(o, "internal_rate_is_input", py::bool_(false)).cast<bool>();
  for (const auto& r : py::getattr(o, "references", py::tuple()))
    s.references.push_back({py::str(r[py::int_(0)]), r[py::int_(1)].cast<double>()});
  return s;
}

}  // namespace

LearningProblem problem_from_dict(const py::handle& h, std::shared_ptr<const HybridSystem> system) {
  if (!py::isinstance<py::dict>(h)) throw py::type_error("problem(seed) must return a dict, got " + std::string(py::str(h.get_type().attr("__name__"))));
  const auto d = py::reinterpret_borrow<py::dict>(h);
  auto get = [&d](const char* k) -> py::object {
    if (!d.contains(k)) throw py::value_error(std::string("problem: no '") + k + "'");
    return d[k];
  };
  const HybridSystem& s = *system;
  LearningProblem p;
  p.controllers.inputs = matrix_of(get("controllers"), s.n_input(), "problem['controllers']");
  p.boundaries.normals = matrix_of(get("normals"), s.n_internal(), "problem['normals']");
  const Eigen::Index eta = p.boundaries.normals.rows();
  p.boundaries.offsets = vector_of(get("offsets"), eta, "problem['offsets']");
  p.boundaries.centre = d.contains("centre") ? vector_of(d["centre"], s.n_internal(), "problem['centre']")
                                             : Eigen::VectorXd((s.lower() + s.upper()) / 2);
  p.boundaries.offset_min = d.contains("offset_min") ? vector_of(d["offset_min"], eta, "problem['offset_min']") : p.boundaries.offsets;
  p.boundaries.offset_max = d.contains("offset_max") ? vector_of(d["offset_max"], eta, "problem['offset_max']") : p.boundaries.offsets;
  p.initial_state = d.contains("initial_state") ? vector_of(d["initial_state"], s.n_state(), "problem['initial_state']")
                                                : Eigen::VectorXd(Eigen::VectorXd::Zero(s.n_state()));
  if (!d.contains("params") && s.n_params() > 0) throw py::value_error("problem: no 'params' (the system has n_params > 0)");
  p.params = d.contains("params") ? vector_of(d["params"], s.n_params(), "problem['params']") : Eigen::VectorXd(0);
  p.system = std::move(system);
  return p;
}

py::dict problem_to_dict(const LearningProblem& p) {
  auto vec = [](const Eigen::VectorXd& v) { return py::array_t<double>(v.size(), v.data()); };
  auto mat = [](const Eigen::MatrixXd& m) {
    py::array_t<double> a({m.rows(), m.cols()});
    auto w = a.mutable_unchecked<2>();
    for (Eigen::Index i = 0; i < m.rows(); ++i)
      for (Eigen::Index j = 0; j < m.cols(); ++j) w(i, j) = m(i, j);
    return a;
  };
  py::dict d;
  d["controllers"] = mat(p.controllers.inputs);
  d["normals"] = mat(p.boundaries.normals);
  d["centre"] = vec(p.boundaries.centre);
  d["offsets"] = vec(p.boundaries.offsets);
  d["offset_min"] = vec(p.boundaries.offset_min);
  d["offset_max"] = vec(p.boundaries.offset_max);
  d["initial_state"] = vec(p.initial_state);
  d["params"] = vec(p.params);
  return d;
}

void register_python_system(const py::object& o, bool replace) {
  auto c = std::make_shared<Callables>();
  c->system = o;
  c->flow = attr(o, "flow");
  c->problem = attr(o, "problem");
  c->segment = py::getattr(o, "segment", py::none());
  for (const auto& [what, f] : {std::pair{"flow", &c->flow}, {"segment", &c->segment}})
    if (!f->is_none() && !PyCallable_Check(f->ptr())) throw py::type_error(std::string("register_system: ") + what + " is not callable");
  if (c->segment.is_none()) c->segment = py::object();
  if (!py::isinstance<py::dict>(c->problem) && !PyCallable_Check(c->problem.ptr()))
    throw py::type_error("register_system: problem must be a callable problem(seed) -> dict, or a dict");
  const PythonSystem::Shape shape = shape_of(o);
  const std::string integrator = py::str(py::getattr(o, "integrator", py::str("dopri")));
  if (integrator == "analytic" && !c->segment) throw py::value_error("register_system: integrator 'analytic' needs a segment()");
  auto system = std::make_shared<const PythonSystem>(shape, c);
  SystemDescriptor d;
  d.name = shape.name;
  d.doc = py::str(py::getattr(o, "doc", py::str("a system defined in Python")));
  d.build = [system, integrator](const SystemKeys&, SystemCache&) {
    SystemBuild b;
    b.system = system;
    b.make_problem = [system](std::uint64_t seed) { return system->problem(seed, system); };
    b.shape_key = "python/" + std::string(system->name());
    b.summary = std::string(system->name()) + " (Python)";
    b.default_integrator = integrator;
    return b;
  };
  try {
    register_system(std::move(d), replace);
  } catch (const ValidationError& e) {
    throw py::value_error("register_system: " + e.reason() + (replace ? "" : " (replace=True replaces a system registered from Python)"));
  }
}

}  // namespace hybridlearn::python
