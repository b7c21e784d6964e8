#pragma once
// Private helpers for the text svkit puts in its error messages and reports, and
// for the stage timings of the reports (src/*.cpp only; not installed).
#include <chrono>
#include <sstream>
#include <string>

namespace svkit::detail {

/// `v` as text with `digits` significant digits; 17 (the default) reads back as
/// the same double.
inline std::string format_number(double v, int digits = 17) {
  std::ostringstream s;
  s.precision(digits);
  s << v;
  return s.str();
}

using Clock = std::chrono::steady_clock;

/// Milliseconds elapsed since `start`.
inline double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

}  // namespace svkit::detail
