#pragma once
/// \file parallel_internal.h
/// Private to src/: svkit's parallel loops, the only place that names the
/// threading back end.
///
/// Default back end: TBB. With SVKIT_STD_THREADS (CMake option of the same
/// name, forced on by SVKIT_TSAN) the loops run on plain std::thread workers
/// instead, so that ThreadSanitizer sees every synchronisation: Debian's TBB
/// is not built with TSan, and its scheduler shows up as false reports.
///
/// Contract for callers (both back ends): `fn` is called on disjoint
/// subranges that together cover the range, in no particular order and from
/// any thread; results must not depend on how the range is split (each
/// worker writes its own slots; reductions are exact and associative).
/// Exceptions thrown by `fn` reach the caller (the first one, when several
/// workers throw). Thread count: svkit::ThreadLimit.
#include <cstddef>

#if defined(SVKIT_STD_THREADS)
#include <algorithm>
#include <functional>
#include <vector>
#else
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_reduce.h>
#endif

namespace svkit::detail {

/// Workers a parallel loop started here can use now (svkit::ThreadLimit, the
/// hardware, the enclosing task arena; 1 inside a std::thread worker). For
/// choosing between a sequential and a parallel algorithm, never for
/// splitting work: results must not depend on it.
[[nodiscard]] std::size_t available_workers();

/// Half-open index range [begin, end) with a grain: subranges handed to a
/// worker hold at most `grain` indices (at least 1).
template <class T = std::size_t>
class Range {
 public:
  Range(T begin, T end, std::size_t grain = 1) : begin_(begin), end_(end), grain_(grain == 0 ? 1 : grain) {}
  [[nodiscard]] T begin() const { return begin_; }
  [[nodiscard]] T end() const { return end_; }
  [[nodiscard]] std::size_t grain() const { return grain_; }
  [[nodiscard]] bool empty() const { return !(begin_ < end_); }
  [[nodiscard]] std::size_t size() const { return empty() ? 0 : static_cast<std::size_t>(end_ - begin_); }

 private:
  T begin_, end_;
  std::size_t grain_;
};

#if defined(SVKIT_STD_THREADS)

/// std::thread back end (parallel.cpp). `planned_workers(chunks)`: how many
/// workers a loop of that many chunks gets (1 inside a worker: nested loops
/// run sequentially on it). `run_chunks` calls `body(c, w)` for every chunk c
/// in [0, chunks) on workers w in [0, workers); the caller is worker 0.
[[nodiscard]] std::size_t planned_workers(std::size_t chunks);
void run_chunks(std::size_t chunks, std::size_t workers,
                const std::function<void(std::size_t chunk, std::size_t worker)>& body);

template <class T>
Range<T> chunk_of(const Range<T>& r, std::size_t c) {
  const std::size_t lo = c * r.grain();
  const std::size_t hi = std::min(r.size(), lo + r.grain());
  return Range<T>(static_cast<T>(r.begin() + static_cast<T>(lo)), static_cast<T>(r.begin() + static_cast<T>(hi)),
                  r.grain());
}

template <class T>
std::size_t chunk_count(const Range<T>& r) {
  return (r.size() + r.grain() - 1) / r.grain();
}

template <class T, class Fn>
void parallel_for(const Range<T>& range, const Fn& fn) {
  if (range.empty()) return;
  const std::size_t chunks = chunk_count(range);
  run_chunks(chunks, planned_workers(chunks), [&](std::size_t c, std::size_t) { fn(chunk_of(range, c)); });
}

template <class T, class V, class Fn, class Join>
V parallel_reduce(const Range<T>& range, const V& identity, const Fn& fn, const Join& join) {
  if (range.empty()) return identity;
  // One accumulator per worker, joined in worker order (exact reductions
  // only, see the contract above).
  const std::size_t chunks = chunk_count(range);
  const std::size_t workers = planned_workers(chunks);
  std::vector<V> acc(workers, identity);
  run_chunks(chunks, workers, [&](std::size_t c, std::size_t w) { acc[w] = fn(chunk_of(range, c), acc[w]); });
  V out = acc[0];
  for (std::size_t w = 1; w < workers; ++w) out = join(out, acc[w]);
  return out;
}

template <class... F>
void parallel_invoke(const F&... fs) {
  const std::function<void()> calls[] = {std::function<void()>(fs)...};
  run_chunks(sizeof...(F), planned_workers(sizeof...(F)), [&](std::size_t c, std::size_t) { calls[c](); });
}

#else

template <class T, class Fn>
void parallel_for(const Range<T>& range, const Fn& fn) {
  tbb::parallel_for(tbb::blocked_range<T>(range.begin(), range.end(), range.grain()),
                    [&](const tbb::blocked_range<T>& r) { fn(Range<T>(r.begin(), r.end(), range.grain())); });
}

template <class T, class V, class Fn, class Join>
V parallel_reduce(const Range<T>& range, const V& identity, const Fn& fn, const Join& join) {
  return tbb::parallel_reduce(
      tbb::blocked_range<T>(range.begin(), range.end(), range.grain()), identity,
      [&](const tbb::blocked_range<T>& r, const V& acc) { return fn(Range<T>(r.begin(), r.end(), range.grain()), acc); },
      join);
}

template <class... F>
void parallel_invoke(const F&... fs) {
  tbb::parallel_invoke(fs...);
}

#endif

}  // namespace svkit::detail
