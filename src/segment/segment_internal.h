#pragma once
// Private checks shared by the S2 stages (src/segment only; not installed).
#include <cmath>

#include "core/text_internal.h"
#include "svkit/error.h"

namespace svkit::detail {

/// R_seed, the scale every S2 stage takes as an argument: finite and > 0.
inline void check_seed_size(double seed_size) {
  if (!(seed_size > 0.0) || !std::isfinite(seed_size))
    throw InvalidArgument("segment: seed size must be finite and > 0, got " + format_number(seed_size, 12));
}

}  // namespace svkit::detail
