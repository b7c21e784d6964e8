#include "svkit/parallel.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <limits>
#include <memory>
#include <string>

#include "core/json_internal.h"
#include "core/parallel_internal.h"
#include "svkit/error.h"

#if defined(SVKIT_STD_THREADS)
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>
#include <vector>
#else
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>
#endif

namespace svkit {

namespace {
int checked_threads(int threads) {
  if (threads < 0) throw InvalidArgument("thread count must be >= 0 (0 = all), got " + std::to_string(threads));
  return threads == 0 ? hardware_threads() : threads;
}

using detail::PipelineItem;
using detail::PipelineStages;

// The threads and the in-flight bound of one ordered_pipeline() run.
struct PipelinePlan {
  std::size_t threads;
  std::size_t max_in_flight;
};

PipelinePlan plan_pipeline(const PipelineParams& params) {
  params.validate();
  const std::size_t available = detail::available_workers();
  const std::size_t threads =
      params.threads > 0 ? std::min(available, static_cast<std::size_t>(params.threads)) : available;
  return {threads, params.max_in_flight > 0 ? params.max_in_flight : 2 * threads};
}

// What both back ends of ordered_pipeline() share: the calls into the stages
// and the choice of the error to rethrow. The back end calls next() from one
// thread at a time, transform() on items from next(), and sink() from one
// thread at a time in input order with every item next() returned.
//
// Invariant giving the documented error rule: stop_after_ is the smallest
// position known to fail (kNone while none). Items up to it run every stage;
// later ones are not asked from the source or skip their transform, and the
// sink drops everything after the first failing item it meets. That item is
// the first failing one in input order, since every earlier item has run.
class PipelineRun {
 public:
  explicit PipelineRun(const PipelineStages& stages) : stages_(stages) {}

  // The next item, or nullptr when the source has ended, has thrown or the
  // run stops.
  std::unique_ptr<PipelineItem> next() {
    if (stop_after_.load() != kNone) return nullptr;
    try {
      std::unique_ptr<PipelineItem> item = stages_.source();
      if (item) item->seq = sourced_++;
      return item;
    } catch (...) {
      source_failed(sourced_, std::current_exception());
      return nullptr;
    }
  }

  // Item `seq` could not be sourced (the source threw, or the back end lost
  // it); the serial source side only.
  void source_failed(std::size_t seq, std::exception_ptr error) {
    source_error_ = std::move(error);
    stop_at(seq);
  }

  void transform(PipelineItem& item) {
    if (item.seq > stop_after_.load()) return;  // never reaches the sink
    try {
      stages_.transform(item);
    } catch (...) {
      item.error = std::current_exception();
      stop_at(item.seq);
    }
  }

  void sink(std::unique_ptr<PipelineItem> item) {
    if (first_error_ || item->seq > stop_after_.load()) return;
    if (!item->error) {
      try {
        stages_.sink(*item);
      } catch (...) {
        item->error = std::current_exception();
      }
    }
    if (item->error) {
      first_error_ = item->error;
      stop_at(item->seq);
    }
  }

  // After the back end has returned from every call.
  void rethrow() const {
    if (first_error_) std::rethrow_exception(first_error_);
    if (source_error_) std::rethrow_exception(source_error_);
  }

 private:
  static constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();

  void stop_at(std::size_t seq) {
    std::size_t cur = stop_after_.load();
    while (seq < cur && !stop_after_.compare_exchange_weak(cur, seq)) {
    }
  }

  const PipelineStages& stages_;
  std::atomic<std::size_t> stop_after_{kNone};
  std::size_t sourced_ = 0;        // source side
  std::exception_ptr source_error_;  // source side
  std::exception_ptr first_error_;   // sink side
};

}  // namespace

void PipelineParams::validate() const {
  if (threads < 0)
    throw InvalidArgument("ordered_pipeline: threads must be >= 0 (0 = all), got " + std::to_string(threads));
}

std::string PipelineParams::to_json() const {
  return detail::json_text({
      {"max_in_flight", max_in_flight}, {"threads", threads}});
}

#if defined(SVKIT_STD_THREADS)

namespace {
std::atomic<int> g_thread_limit{0};  // 0: all hardware threads
thread_local bool t_in_worker = false;
// Threads a loop started on this thread may use at most (0: no cap); set
// while an ordered_pipeline() run with one worker executes on it.
thread_local std::size_t t_thread_cap = 0;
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
  auto n = static_cast<std::size_t>(limit > 0 ? limit : hardware_threads());
  if (t_thread_cap > 0) n = std::min(n, t_thread_cap);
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

namespace {

// ordered_pipeline() on `workers` threads (the caller and workers - 1 more),
// each taking whatever work is open, in this order: the results ready for
// the sink (freeing room in the window), the next item from the source
// while the window has room, the oldest item waiting for its transform.
// window_ holds the items in flight in input order, from the oldest not yet
// through the sink; the serial stages are serialised by `sourcing_` and
// `sinking_`, everything else by `mutex_`.
class PipelineScheduler {
 public:
  PipelineScheduler(PipelineRun& run, std::size_t max_in_flight) : run_(run), max_in_flight_(max_in_flight) {}

  void run(std::size_t workers) {
    std::vector<std::thread> threads;
    threads.reserve(workers - 1);
    try {
      for (std::size_t w = 1; w < workers; ++w)
        threads.emplace_back([this] {
          t_in_worker = true;
          work();
        });
    } catch (...) {  // no more threads: the ones running (the caller at least) do all the work
    }
    const bool was_in_worker = t_in_worker;
    t_in_worker = true;
    work();
    t_in_worker = was_in_worker;
    for (std::thread& t : threads) t.join();
  }

 private:
  struct Entry {
    std::unique_ptr<PipelineItem> item;
    bool transformed = false;
  };

  void work() {
    std::unique_lock lock(mutex_);
    for (;;) {
      if (!sinking_ && !window_.empty() && window_.front().transformed) {
        sink_ready(lock);
      } else if (!sourcing_ && !source_done_ && window_.size() < max_in_flight_) {
        source_one(lock);
      } else if (next_transform_ < first_seq_ + window_.size()) {
        transform_one(lock);
      } else if (source_done_ && next_transform_ == first_seq_ + window_.size()) {
        return;  // what is left is in the hands of other threads
      } else {
        wake_.wait(lock);
      }
    }
  }

  void sink_ready(std::unique_lock<std::mutex>& lock) {
    sinking_ = true;
    while (!window_.empty() && window_.front().transformed) {
      std::unique_ptr<PipelineItem> item = std::move(window_.front().item);
      lock.unlock();
      run_.sink(std::move(item));
      lock.lock();
      window_.pop_front();  // its room only now: the bound counts items until their sink returns
      ++first_seq_;
    }
    sinking_ = false;
    wake_.notify_all();
  }

  void source_one(std::unique_lock<std::mutex>& lock) {
    sourcing_ = true;
    lock.unlock();
    std::unique_ptr<PipelineItem> item = run_.next();
    lock.lock();
    sourcing_ = false;
    if (!item) {
      source_done_ = true;
    } else {
      const std::size_t seq = item->seq;
      try {
        window_.push_back(Entry{std::move(item), false});
      } catch (...) {
        run_.source_failed(seq, std::current_exception());
        source_done_ = true;
      }
    }
    wake_.notify_all();
  }

  void transform_one(std::unique_lock<std::mutex>& lock) {
    PipelineItem* item = window_[next_transform_ - first_seq_].item.get();
    ++next_transform_;
    lock.unlock();
    run_.transform(*item);
    lock.lock();
    window_[item->seq - first_seq_].transformed = true;  // still in the window: not through the sink
  }

  PipelineRun& run_;
  const std::size_t max_in_flight_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Entry> window_;
  std::size_t first_seq_ = 0;       // position of window_.front()
  std::size_t next_transform_ = 0;  // position of the oldest item waiting for its transform
  bool sourcing_ = false, sinking_ = false, source_done_ = false;
};

}  // namespace

namespace detail {

void run_pipeline(const PipelineStages& stages, const PipelineParams& params) {
  const PipelinePlan plan = plan_pipeline(params);
  PipelineRun run(stages);
  const std::size_t workers = std::min(plan.threads, plan.max_in_flight);
  if (workers <= 1) {
    // One item at a time on this thread; the stages' own loops may use the
    // threads planned, no more.
    const std::size_t previous_cap = t_thread_cap;
    t_thread_cap = plan.threads;
    while (std::unique_ptr<PipelineItem> item = run.next()) {
      run.transform(*item);
      run.sink(std::move(item));
    }
    t_thread_cap = previous_cap;
  } else {
    // Each worker runs its stages' own loops sequentially (t_in_worker), so
    // the run uses `workers` threads in all.
    PipelineScheduler(run, plan.max_in_flight).run(workers);
  }
  run.rethrow();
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

void run_pipeline(const PipelineStages& stages, const PipelineParams& params) {
  const PipelinePlan plan = plan_pipeline(params);
  PipelineRun run(stages);
  // Each stage call is isolated: a thread waiting inside a stage's own
  // parallel loop only takes tasks of that loop, never another stage call.
  const auto source = tbb::make_filter<void, PipelineItem*>(
      tbb::filter_mode::serial_in_order, [&](tbb::flow_control& fc) -> PipelineItem* {
        std::unique_ptr<PipelineItem> item = tbb::this_task_arena::isolate([&] { return run.next(); });
        if (!item) fc.stop();
        return item.release();
      });
  const auto transform =
      tbb::make_filter<PipelineItem*, PipelineItem*>(tbb::filter_mode::parallel, [&](PipelineItem* item) {
        tbb::this_task_arena::isolate([&] { run.transform(*item); });
        return item;
      });
  // Owns the item again: every item the source gave reaches this filter, as
  // no stage call lets an exception into TBB.
  const auto sink = tbb::make_filter<PipelineItem*, void>(tbb::filter_mode::serial_in_order, [&](PipelineItem* item) {
    tbb::this_task_arena::isolate([&] { run.sink(std::unique_ptr<PipelineItem>(item)); });
  });
  // The arena bounds the run's threads, the stages' own loops included.
  tbb::task_arena arena(static_cast<int>(plan.threads));
  arena.execute([&] { tbb::parallel_pipeline(plan.max_in_flight, source & transform & sink); });
  run.rethrow();
}

}  // namespace detail

#endif

}  // namespace svkit
