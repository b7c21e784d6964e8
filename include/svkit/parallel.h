#pragma once
/// \file parallel.h
/// Thread control. svkit stages run in parallel where it pays (on TBB, or on
/// std::thread workers in a build with SVKIT_STD_THREADS) and give identical
/// results for any thread count; this only changes speed. ordered_pipeline()
/// runs a caller's own stream of items (frames, files) the same way.
#include <cstddef>
#include <exception>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>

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

/// Bounds of an ordered_pipeline() run.
struct PipelineParams {
  /// Items taken from the source and not yet through the sink, at most
  /// [count]; bounds the memory items and results hold. 0 = twice the
  /// threads the run uses.
  std::size_t max_in_flight = 0;
  /// Threads the run uses, the stages' own svkit loops included [count],
  /// >= 0; 0 = as many as svkit may use here (a ThreadLimit in effect, else
  /// all hardware threads). Never more than a ThreadLimit in effect allows.
  int threads = 0;
  void validate() const;  ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

namespace detail {
/// Type-erased item of ordered_pipeline(); parallel.cpp runs the stages.
struct PipelineItem {
  virtual ~PipelineItem() = default;
  std::size_t seq = 0;       ///< position in input order
  std::exception_ptr error;  ///< thrown by the transform or the sink
};
struct PipelineStages {
  std::function<std::unique_ptr<PipelineItem>()> source;  ///< nullptr: no more items
  std::function<void(PipelineItem&)> transform;
  std::function<void(PipelineItem&)> sink;
};
void run_pipeline(const PipelineStages& stages, const PipelineParams& params);
}  // namespace detail

/// Streams items through three stages: `source()` returns the next item
/// (std::optional<T>; std::nullopt ends the stream), `transform(T&&)` turns
/// an item into a result R, and `sink(R&&)` consumes the results.
///
/// - `source` is called from one thread at a time, `sink` likewise and in
///   input order: the sink sees result k only after results 0..k-1.
///   `transform` runs on up to `params.threads` items at once, from any
///   thread (the calling one included). The source, the transforms and the
///   sink may run at the same time: state they share needs its own
///   synchronisation. No stage is re-entered on a thread while it waits in
///   svkit's own parallel loops.
/// - At most `params.max_in_flight` items are alive between the source
///   returning them and the sink returning: the source waits for the sink.
///   An item is destroyed when its transform returns, a result when its
///   sink returns.
/// - Errors: when a stage throws, the run stops (the source is not called
///   again, later items skip their transform) and, once every call in
///   progress has returned, the exception of the first failing item in
///   input order is rethrown; a throwing source counts as the item it was
///   asked for. The sink has then been called for every item before that
///   one and for none after it, so what reached the sink and what the
///   caller catches do not depend on thread count or timing.
///
/// Example: mesh the frames of a capture, written in frame order.
/// \code
///   svkit::ordered_pipeline(
///       [&]() -> std::optional<svkit::VelodyneFrame> { ... read the next frame ... },
///       [&](svkit::VelodyneFrame&& f) { return svkit::reconstruct_lidar_frame(f.cloud); },
///       [&](svkit::LidarMeshResult&& r) { ... write r.mesh ... },
///       {.max_in_flight = 8});
/// \endcode
/// Throws svkit::InvalidArgument on bad `params`, else what the stages throw.
template <class Source, class Transform, class Sink>
void ordered_pipeline(Source&& source, Transform&& transform, Sink&& sink, const PipelineParams& params = {}) {
  using Next = std::invoke_result_t<Source&>;
  using Item = typename Next::value_type;
  static_assert(std::is_same_v<Next, std::optional<Item>>, "ordered_pipeline: the source returns std::optional<T>");
  using Result = std::invoke_result_t<Transform&, Item&&>;
  static_assert(!std::is_void_v<Result>, "ordered_pipeline: the transform returns the result the sink consumes");
  struct Box final : detail::PipelineItem {
    std::optional<Item> item;
    std::optional<Result> result;
  };
  detail::PipelineStages stages;
  stages.source = [&]() -> std::unique_ptr<detail::PipelineItem> {
    auto box = std::make_unique<Box>();
    box->item = std::invoke(source);
    if (!box->item) return nullptr;
    return box;
  };
  stages.transform = [&](detail::PipelineItem& b) {
    Box& box = static_cast<Box&>(b);
    box.result.emplace(std::invoke(transform, std::move(*box.item)));
    box.item.reset();
  };
  stages.sink = [&](detail::PipelineItem& b) {
    Box& box = static_cast<Box&>(b);
    std::invoke(sink, std::move(*box.result));
    box.result.reset();
  };
  detail::run_pipeline(stages, params);
}

}  // namespace svkit
