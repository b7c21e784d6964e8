#pragma once
// Private random-number helpers whose results are defined by svkit itself, not by
// the standard library's distributions, so that synthetic scenes and sampled
// estimates are the same on every platform (src/*.cpp only; not installed).
#include <cstdint>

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

}  // namespace svkit::detail
