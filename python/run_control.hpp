#pragma once
// Long C++ work from Python: it runs on its own thread with the GIL released, while the calling
// thread wakes every 50 ms, takes the GIL, lets Python run its signal handlers (Ctrl-C raises
// KeyboardInterrupt there) and reports progress. When a poll raises, `stop` is set so the work
// winds down (finished learners kept), the work is joined, and the exception is raised again.
#include <pybind11/pybind11.h>

#include <atomic>
#include <functional>
#include <string>

namespace hybridlearn::python {

struct Progress {
  std::atomic<int> done{0};
  int total = 0;
};

// progress: None (a bar on stderr when it is a terminal or Jupyter runs us), False (nothing), or
// a callable(done, total) called from the calling thread.
void run_interruptible(const std::function<void()>& work, std::atomic<bool>& stop, const Progress& progress,
                       const pybind11::object& on_progress, const std::string& what);

}  // namespace hybridlearn::python
