#pragma once
/// \file parallel.h
/// Thread control. svkit stages run in parallel where it pays (on TBB, or on
/// std::thread workers in a build with SVKIT_STD_THREADS) and give identical
/// results for any thread count; this only changes speed.
#include <memory>

namespace svkit {

/// Limits the number of worker threads svkit uses while the object lives.
/// `threads` = 0 means "all hardware threads".
class ThreadLimit {
 public:
  explicit ThreadLimit(int threads);
  ~ThreadLimit();
  ThreadLimit(const ThreadLimit&) = delete;
  ThreadLimit& operator=(const ThreadLimit&) = delete;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Number of hardware threads available to this process.
[[nodiscard]] int hardware_threads();

}  // namespace svkit
