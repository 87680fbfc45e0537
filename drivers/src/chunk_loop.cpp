#include "hybridlearn/drivers/chunk_loop.hpp"

#include <memory>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#if defined(__SANITIZE_THREAD__)
#include <sanitizer/tsan_interface.h>
#endif

namespace hybridlearn {
namespace {

// Debian's libtbb is not built with ThreadSanitizer, so the order TBB itself guarantees (the
// caller's set-up before a worker runs a chunk, every chunk before parallel_for returns) is
// invisible to TSan. Under -fsanitize=thread these annotations restate that order on one tag,
// so the tsan preset checks the drivers' own accesses (tests/tsan.supp then only needs to cover
// TBB's inline templates); chunks running at the same time stay unordered. No-ops otherwise.
#if defined(__SANITIZE_THREAD__)
char tbb_order_tag;
void tbb_order_release() { __tsan_release(&tbb_order_tag); }
void tbb_order_acquire() { __tsan_acquire(&tbb_order_tag); }
#else
void tbb_order_release() {}
void tbb_order_acquire() {}
#endif
// Both also on the way out of an exception (a chunk that throws a ValidationError).
struct HandOver {  // around the whole parallel section, on the caller's thread
  HandOver() { tbb_order_release(); }
  ~HandOver() { tbb_order_acquire(); }
};
struct TakeOver {  // around one task's chunks, on a worker
  TakeOver() { tbb_order_acquire(); }
  ~TakeOver() { tbb_order_release(); }
};

}  // namespace

void for_each_chunk(int chunks, int threads, const IntegratorFactory& make_integrator, const ChunkBody& run_chunk) {
  tbb::enumerable_thread_specific<std::unique_ptr<SegmentIntegrator>> integrators(
      [&] { return make_integrator(); });
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  const HandOver hand_over;
  arena.execute([&] {
    // Grain 1: a chunk is already a whole batch of learners.
    tbb::parallel_for(tbb::blocked_range<int>(0, chunks, 1), [&](const tbb::blocked_range<int>& r) {
      const TakeOver take_over;
      for (int c = r.begin(); c != r.end(); ++c) run_chunk(c, *integrators.local());
    });
  });
}

}  // namespace hybridlearn
