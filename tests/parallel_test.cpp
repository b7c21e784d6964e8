// ordered_pipeline: results reach the sink in input order for 1..8 threads;
// never more items alive than the bound, never more transforms at once than
// the threads (a ThreadLimit included); a bound of 1 runs item by item; an
// empty source; the first failing item in input order is the error rethrown
// (from the transform, the source or the sink), the sink has then seen
// exactly the items before it, the source stops and nothing leaks; stages
// that run svkit's own parallel loops get the results those loops give
// outside; move-only items; bad parameters.
#include "svkit/parallel.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/normals.h"

namespace svkit {
namespace {

constexpr int kMaxThreads = 8;

// Uneven work, so that later items often finish before earlier ones.
void busy(std::size_t i) { std::this_thread::sleep_for(std::chrono::microseconds((i * 7919) % 13 * 40)); }

// Highest value a counter reached, kept by the counter itself.
class PeakCounter {
 public:
  void enter() {
    const int now = ++current_;
    int seen = peak_.load();
    while (now > seen && !peak_.compare_exchange_weak(seen, now)) {
    }
  }
  void leave() { --current_; }
  [[nodiscard]] int peak() const { return peak_.load(); }
  [[nodiscard]] int current() const { return current_.load(); }

 private:
  std::atomic<int> current_{0}, peak_{0};
};

// Counts its instances (moved-from ones too): 0 after a run means nothing leaked.
struct Tracked {
  static inline std::atomic<int> alive{0};
  std::size_t value = 0;
  explicit Tracked(std::size_t v) : value(v) { ++alive; }
  Tracked(Tracked&& o) noexcept : value(o.value) { ++alive; }
  Tracked& operator=(Tracked&&) = default;
  ~Tracked() { --alive; }
};

// A source of the items 0..n-1; `next` is how many it gave. Each item
// enters `live` when given (the sink is to make it leave).
struct Counting {
  std::size_t n;
  PeakCounter* live = nullptr;
  std::size_t next = 0;
  std::optional<std::size_t> operator()() {
    if (next == n) return std::nullopt;
    if (live) live->enter();
    return next++;
  }
};

TEST(OrderedPipeline, ResultsReachTheSinkInInputOrderForAnyThreadCount) {
  constexpr std::size_t kItems = 300;
  for (int threads = 1; threads <= kMaxThreads; ++threads) {
    for (std::size_t bound : {0, 1, 3, 64}) {
      std::vector<std::size_t> got;
      ordered_pipeline(
          Counting{kItems},
          [](std::size_t i) {
            busy(i);
            return i * i;
          },
          [&](std::size_t r) { got.push_back(r); }, {.max_in_flight = bound, .threads = threads});
      ASSERT_EQ(got.size(), kItems) << threads << " threads, bound " << bound;
      for (std::size_t i = 0; i < kItems; ++i) ASSERT_EQ(got[i], i * i) << threads << " threads, bound " << bound;
    }
  }
}

// An item is alive from the source returning it until the sink returns.
TEST(OrderedPipeline, NeverMoreItemsInFlightThanTheBound) {
  for (int threads = 1; threads <= kMaxThreads; ++threads) {
    for (std::size_t bound : {1, 2, 5}) {
      PeakCounter live, running;
      ordered_pipeline(
          Counting{120, &live},
          [&](std::size_t i) {
            running.enter();
            busy(i);
            running.leave();
            return i;
          },
          [&](std::size_t) { live.leave(); }, {.max_in_flight = bound, .threads = threads});
      EXPECT_LE(live.peak(), static_cast<int>(bound)) << threads << " threads";
      EXPECT_GE(live.peak(), 1);
      EXPECT_EQ(live.current(), 0);
      EXPECT_LE(running.peak(), std::min(threads, static_cast<int>(bound))) << threads << " threads, bound " << bound;
    }
  }
}

TEST(OrderedPipeline, DefaultBoundIsTwiceTheThreads) {
  for (int threads = 1; threads <= 4; ++threads) {
    PeakCounter live;
    ordered_pipeline(
        Counting{100, &live},
        [](std::size_t i) {
          busy(i);
          return i;
        },
        [&](std::size_t) { live.leave(); }, {.threads = threads});
    EXPECT_LE(live.peak(), 2 * threads);
  }
}

TEST(OrderedPipeline, ThreadLimitCapsTheTransformsRunningAtOnce) {
  const ThreadLimit limit(1);
  PeakCounter running;
  ordered_pipeline(
      Counting{40},
      [&](std::size_t i) {
        running.enter();
        busy(i);
        running.leave();
        return i;
      },
      [](std::size_t) {}, {.max_in_flight = 8, .threads = kMaxThreads});
  EXPECT_EQ(running.peak(), 1);
}

// With room for one item, every item goes through all three stages before
// the source is asked for the next.
TEST(OrderedPipeline, BoundOfOneRunsItemByItem) {
  for (int threads = 1; threads <= kMaxThreads; ++threads) {
    std::mutex m;
    std::vector<std::string> events;
    const auto log = [&](std::string e) {
      const std::lock_guard lock(m);
      events.push_back(std::move(e));
    };
    Counting count{20};
    ordered_pipeline(
        [&] {
          std::optional<std::size_t> i = count();
          if (i) log("s" + std::to_string(*i));
          return i;
        },
        [&](std::size_t i) {
          log("t" + std::to_string(i));
          return i;
        },
        [&](std::size_t i) { log("k" + std::to_string(i)); }, {.max_in_flight = 1, .threads = threads});
    std::vector<std::string> expected;
    for (int i = 0; i < 20; ++i)
      for (const char* stage : {"s", "t", "k"}) expected.push_back(stage + std::to_string(i));
    EXPECT_EQ(events, expected) << threads << " threads";
  }
}

TEST(OrderedPipeline, EmptySourceCallsNeitherTransformNorSink) {
  for (int threads = 1; threads <= kMaxThreads; ++threads) {
    int source_calls = 0;
    std::atomic<int> other_calls{0};
    ordered_pipeline(
        [&]() -> std::optional<int> {
          ++source_calls;
          return std::nullopt;
        },
        [&](int i) {
          ++other_calls;
          return i;
        },
        [&](int) { ++other_calls; }, {.threads = threads});
    EXPECT_EQ(source_calls, 1);
    EXPECT_EQ(other_calls.load(), 0);
  }
}

// Items 30 and 60 throw; 60 usually throws first (30 works longer). The
// error seen is always 30's, and the sink has had 0..29 exactly.
TEST(OrderedPipeline, TransformErrorOfTheFirstFailingItemInInputOrderPropagates) {
  for (int threads = 1; threads <= kMaxThreads; ++threads) {
    std::vector<std::size_t> sunk;
    Counting count{1000};
    const std::size_t bound = 40;
    try {
      ordered_pipeline(
          [&] {
            std::optional<Tracked> t;
            if (std::optional<std::size_t> i = count()) t.emplace(*i);
            return t;
          },
          [](Tracked&& t) {
            if (t.value == 30) std::this_thread::sleep_for(std::chrono::milliseconds(20));
            if (t.value == 30 || t.value == 60) throw AlgorithmError("item " + std::to_string(t.value));
            return Tracked(t.value * 2);
          },
          [&](Tracked&& r) { sunk.push_back(r.value / 2); }, {.max_in_flight = bound, .threads = threads});
      FAIL() << "no exception, " << threads << " threads";
    } catch (const AlgorithmError& e) {
      EXPECT_STREQ(e.what(), "item 30") << threads << " threads";
    }
    ASSERT_EQ(sunk.size(), 30u) << threads << " threads";
    for (std::size_t i = 0; i < sunk.size(); ++i) EXPECT_EQ(sunk[i], i);
    // The source stops: what it gave after item 30 fits in the window.
    EXPECT_LE(count.next, 31 + bound) << threads << " threads";
    EXPECT_EQ(Tracked::alive.load(), 0) << "items or results leaked, " << threads << " threads";
  }
}

TEST(OrderedPipeline, SourceErrorPropagatesAfterTheItemsBeforeIt) {
  for (int threads = 1; threads <= kMaxThreads; ++threads) {
    std::vector<std::size_t> sunk;
    std::size_t calls = 0;
    try {
      ordered_pipeline(
          [&]() -> std::optional<Tracked> {
            if (calls == 40) throw IoError("source at 40");
            return Tracked(calls++);
          },
          [](Tracked&& t) {
            busy(t.value);
            return std::move(t);
          },
          [&](Tracked&& r) { sunk.push_back(r.value); }, {.max_in_flight = 6, .threads = threads});
      FAIL() << "no exception, " << threads << " threads";
    } catch (const IoError& e) {
      EXPECT_STREQ(e.what(), "source at 40");
    }
    ASSERT_EQ(sunk.size(), 40u) << threads << " threads";
    for (std::size_t i = 0; i < sunk.size(); ++i) EXPECT_EQ(sunk[i], i);
    EXPECT_EQ(calls, 40u) << "the source was called again after it threw";
    EXPECT_EQ(Tracked::alive.load(), 0);
  }
}

// A transform failing before the source does is earlier in input order.
TEST(OrderedPipeline, TransformErrorBeforeASourceErrorWins) {
  for (int threads = 1; threads <= kMaxThreads; ++threads) {
    std::size_t calls = 0;
    std::size_t sunk = 0;
    try {
      ordered_pipeline(
          [&]() -> std::optional<std::size_t> {
            if (calls == 12) throw IoError("source at 12");
            return calls++;
          },
          [](std::size_t i) {
            if (i == 10) {
              std::this_thread::sleep_for(std::chrono::milliseconds(10));
              throw AlgorithmError("transform at 10");
            }
            return i;
          },
          [&](std::size_t) { ++sunk; }, {.max_in_flight = 16, .threads = threads});
      FAIL() << "no exception";
    } catch (const Error& e) {
      EXPECT_STREQ(e.what(), "transform at 10") << threads << " threads";
    }
    EXPECT_EQ(sunk, 10u);
  }
}

TEST(OrderedPipeline, SinkErrorStopsTheRun) {
  for (int threads = 1; threads <= kMaxThreads; ++threads) {
    std::vector<std::size_t> sunk;
    Counting count{500};
    try {
      ordered_pipeline(
          count, [](std::size_t i) { return i; },
          [&](std::size_t i) {
            sunk.push_back(i);
            if (i == 5) throw IoError("cannot write 5");
          },
          {.max_in_flight = 4, .threads = threads});
      FAIL() << "no exception";
    } catch (const IoError& e) {
      EXPECT_STREQ(e.what(), "cannot write 5");
    }
    EXPECT_EQ(sunk, (std::vector<std::size_t>{0, 1, 2, 3, 4, 5})) << threads << " threads";
    EXPECT_LE(count.next, 6u + 4u);
  }
}

TEST(OrderedPipeline, MoveOnlyItemsAndResults) {
  for (int threads : {1, 3}) {
    std::vector<int> got;
    int next = 0;
    ordered_pipeline(
        [&]() -> std::optional<std::unique_ptr<int>> {
          if (next == 50) return std::nullopt;
          return std::make_unique<int>(next++);
        },
        [](std::unique_ptr<int>&& p) { return std::make_unique<int>(*p + 1); },
        [&](std::unique_ptr<int>&& r) { got.push_back(*r); }, {.threads = threads});
    ASSERT_EQ(got.size(), 50u);
    for (int i = 0; i < 50; ++i) EXPECT_EQ(got[static_cast<std::size_t>(i)], i + 1);
  }
}

// Transforms that run svkit's parallel stages themselves (nested loops) give
// what the stage gives on its own.
TEST(OrderedPipeline, TransformsMayRunSvkitsParallelStages) {
  std::vector<std::vector<Eigen::Vector3d>> clouds;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int c = 0; c < 6; ++c) {
    std::vector<Eigen::Vector3d>& pts = clouds.emplace_back();
    for (int i = 0; i < 3000; ++i) pts.emplace_back(u(rng), u(rng), 0.1 * c + 0.01 * u(rng));
  }
  std::vector<std::vector<Eigen::Vector3f>> expected;
  for (const auto& pts : clouds) expected.push_back(estimate_normals(pts));
  for (int threads : {1, 2, 4}) {
    std::size_t next = 0;
    std::vector<std::vector<Eigen::Vector3f>> got;
    ordered_pipeline(
        [&]() -> std::optional<std::size_t> {
          if (next == clouds.size()) return std::nullopt;
          return next++;
        },
        [&](std::size_t c) { return estimate_normals(clouds[c]); },
        [&](std::vector<Eigen::Vector3f>&& n) { got.push_back(std::move(n)); }, {.threads = threads});
    ASSERT_EQ(got.size(), expected.size());
    for (std::size_t c = 0; c < got.size(); ++c) EXPECT_EQ(got[c], expected[c]) << threads << " threads";
  }
}

TEST(OrderedPipeline, BadParametersThrowBeforeAnyStageRuns) {
  bool called = false;
  EXPECT_THROW(ordered_pipeline(
                   [&]() -> std::optional<int> {
                     called = true;
                     return std::nullopt;
                   },
                   [](int i) { return i; }, [](int) {}, {.threads = -1}),
               InvalidArgument);
  EXPECT_FALSE(called);
}

}  // namespace
}  // namespace svkit
