#include "svkit/parallel.h"

#include <algorithm>
#include <limits>
#include <string>

#include "core/parallel_internal.h"
#include "svkit/error.h"

#if defined(SVKIT_STD_THREADS)
#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>
#else
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/task_arena.h>
#endif

namespace svkit {

namespace {
int checked_threads(int threads) {
  if (threads < 0) throw InvalidArgument("thread count must be >= 0 (0 = all), got " + std::to_string(threads));
  return threads == 0 ? hardware_threads() : threads;
}
}  // namespace

#if defined(SVKIT_STD_THREADS)

namespace {
std::atomic<int> g_thread_limit{0};  // 0: all hardware threads
thread_local bool t_in_worker = false;
}  // namespace

struct ThreadLimit::Impl {
  int previous;
};

ThreadLimit::ThreadLimit(int threads) {
  const int n = checked_threads(threads);
  impl_ = std::make_unique<Impl>(Impl{g_thread_limit.exchange(n)});
}

ThreadLimit::~ThreadLimit() { g_thread_limit.store(impl_->previous); }

int hardware_threads() { return static_cast<int>(std::max(1u, std::thread::hardware_concurrency())); }

namespace detail {

std::size_t planned_workers(std::size_t chunks) {
  if (t_in_worker || chunks <= 1) return 1;
  const int limit = g_thread_limit.load();
  const auto n = static_cast<std::size_t>(limit > 0 ? limit : hardware_threads());
  return std::max<std::size_t>(1, std::min(n, chunks));
}

std::size_t available_workers() { return planned_workers(std::numeric_limits<std::size_t>::max()); }

void run_chunks(std::size_t chunks, std::size_t workers,
                const std::function<void(std::size_t chunk, std::size_t worker)>& body) {
  if (workers <= 1) {
    for (std::size_t c = 0; c < chunks; ++c) body(c, 0);
    return;
  }
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&](std::size_t w) {
    for (;;) {
      const std::size_t c = next.fetch_add(1, std::memory_order_relaxed);
      if (c >= chunks || failed.load()) return;
      try {
        body(c, w);
      } catch (...) {
        const std::lock_guard lock(error_mutex);
        if (!error) error = std::current_exception();
        failed.store(true);
      }
    }
  };
  std::vector<std::thread> threads;
  threads.reserve(workers - 1);
  try {
    for (std::size_t w = 1; w < workers; ++w)
      threads.emplace_back([&work, w] {
        t_in_worker = true;
        work(w);
      });
  } catch (...) {  // no more threads: the ones running finish the chunks
    if (threads.empty()) throw;
  }
  const bool was_in_worker = t_in_worker;
  t_in_worker = true;
  work(0);
  t_in_worker = was_in_worker;
  for (std::thread& t : threads) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace detail

#else

struct ThreadLimit::Impl {
  tbb::global_control control;
  explicit Impl(int n) : control(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(n)) {}
};

ThreadLimit::ThreadLimit(int threads) { impl_ = std::make_unique<Impl>(checked_threads(threads)); }

ThreadLimit::~ThreadLimit() = default;

int hardware_threads() { return tbb::info::default_concurrency(); }

namespace detail {

std::size_t available_workers() {
  const std::size_t limit = tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
  const auto arena = static_cast<std::size_t>(std::max(1, tbb::this_task_arena::max_concurrency()));
  return std::max<std::size_t>(1, std::min(limit, arena));
}

}  // namespace detail

#endif

}  // namespace svkit
