#include "run_control.hpp"

#include <chrono>
#include <exception>
#include <future>
#include <thread>

namespace py = pybind11;

namespace hybridlearn::python {

namespace {

bool interactive() {
  const py::module_ sys = py::module_::import("sys");
  if (sys.attr("modules").contains("ipykernel")) return true;
  const py::object err = sys.attr("stderr");
  return !err.is_none() && py::hasattr(err, "isatty") && err.attr("isatty")().cast<bool>();
}

// The progress reporter the caller asked for: a callable, a text bar, or nothing.
std::function<void(int, int)> reporter(const py::object& on_progress, const std::string& what) {
  if (!on_progress.is_none() && PyCallable_Check(on_progress.ptr())) return [on_progress](int d, int t) { on_progress(d, t); };
  const bool bar = on_progress.is_none() ? interactive() : py::bool_(on_progress).cast<bool>();
  if (!bar) return nullptr;
  return [what, last = -1](int d, int t) mutable {
    if (d == last) return;
    last = d;
    const int w = 30, fill = t > 0 ? w * d / t : w;
    const std::string line = "\r" + what + " [" + std::string(static_cast<std::size_t>(fill), '#') +
                             std::string(static_cast<std::size_t>(w - fill), '.') + "] " + std::to_string(d) + "/" +
                             std::to_string(t) + " learners" + (d == t ? "\n" : "");
    py::module_::import("sys").attr("stderr").attr("write")(line);
  };
}

}  // namespace

void run_interruptible(const std::function<void()>& work, std::atomic<bool>& stop, const Progress& progress,
                       const py::object& on_progress, const std::string& what) {
  const auto report = reporter(on_progress, what);
  std::exception_ptr failure;
  std::future<void> done;
  {
    py::gil_scoped_release release;
    done = std::async(std::launch::async, [&] {
      try {
        work();
      } catch (...) {
        failure = std::current_exception();
      }
    });
  }
  std::exception_ptr raised;  // from a poll: Ctrl-C, or the progress callback
  int reported = -1;            // the callback hears each count once, not every 50 ms
  auto report_if_new = [&] {
    const int d = progress.done.load();
    if (report && d != reported) report(d, progress.total);
    reported = d;
  };
  while (true) {
    bool finished = false;
    {
      py::gil_scoped_release release;
      finished = done.wait_for(std::chrono::milliseconds(50)) == std::future_status::ready;
    }
    if (finished) break;
    if (raised) continue;  // stopping: wait for the work to wind down
    try {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      report_if_new();
    } catch (...) {
      raised = std::current_exception();
      stop = true;
    }
  }
  done.get();
  if (raised) std::rethrow_exception(raised);
  if (failure) std::rethrow_exception(failure);
  report_if_new();
}

}  // namespace hybridlearn::python
