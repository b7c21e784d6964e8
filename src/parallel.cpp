#include "svkit/parallel.h"

#include <tbb/global_control.h>
#include <tbb/info.h>

#include "svkit/error.h"

namespace svkit {

struct ThreadLimit::Impl {
  tbb::global_control control;
  explicit Impl(int n) : control(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(n)) {}
};

ThreadLimit::ThreadLimit(int threads) {
  if (threads < 0) throw InvalidArgument("thread count must be >= 0 (0 = all), got " + std::to_string(threads));
  impl_ = std::make_unique<Impl>(threads == 0 ? hardware_threads() : threads);
}

ThreadLimit::~ThreadLimit() = default;

int hardware_threads() { return tbb::info::default_concurrency(); }

}  // namespace svkit
