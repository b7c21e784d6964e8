#pragma once
// Private random-number helpers whose results are defined by svkit itself, not by
// the standard library's distributions, so that synthetic scenes and sampled
// estimates are the same on every platform (src/*.cpp only; not installed).
// std::mt19937_64 is specified to the bit by the standard; the distributions
// of <random> are not, so the draws below are written out.
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

namespace svkit::detail {

/// One step of SplitMix64: advances `state` and returns 64 well-mixed bits
/// (used to seed the engines from small user seeds).
inline std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// Uniform in [0, 1) from the top 53 of 64 random bits.
inline double to_unit(std::uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }

/// The draws of both generators below, over `Source::bits()` (64 random bits
/// a call). Each draw consumes a fixed number of bits calls, in the order
/// written, so a sequence of draws is reproducible.
template <class Source>
class RandomDraws {
 public:
  /// Uniform in [0, 1): one call.
  double unit() { return to_unit(static_cast<Source&>(*this).bits()); }
  /// Uniform in [lo, hi): one call.
  double uniform(double lo, double hi) { return lo + (hi - lo) * unit(); }
  /// Standard normal (Box-Muller, the cosine branch): two calls.
  double normal() {
    const double u1 = 1.0 - unit(), u2 = unit();  // u1 in (0, 1]: its log is finite
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }
};

/// A sequential stream from one seed: std::mt19937_64 seeded with
/// splitmix64 of the seed, so that nearby seeds give unrelated streams.
class SeededRng : public RandomDraws<SeededRng> {
 public:
  explicit SeededRng(std::uint64_t seed) {
    std::uint64_t s = seed;
    engine_.seed(splitmix64(s));
  }
  std::uint64_t bits() { return engine_(); }

 private:
  std::mt19937_64 engine_;
};

/// A stream that is a function of (key, index) only, for work split across
/// threads (one stream per ray or pixel), so results do not depend on the
/// thread count. `key` mixes the user's seed with a constant per use, so two
/// uses with the same seed draw different streams.
class IndexedRng : public RandomDraws<IndexedRng> {
 public:
  IndexedRng(std::uint64_t key, std::uint64_t index) {
    state_ = key;
    state_ = splitmix64(state_) ^ (index * 0xD1B54A32D192ED03ull);
  }
  std::uint64_t bits() { return splitmix64(state_); }

 private:
  std::uint64_t state_;
};

}  // namespace svkit::detail
