#pragma once
/// \file progress.h
/// Progress reporting for long stages. The callback receives the fraction done
/// in [0, 1]; returning false cancels the stage, which then throws
/// svkit::Cancelled without leaving partial results behind.
#include <functional>

namespace svkit {

using ProgressCallback = std::function<bool(double fraction_done)>;

}  // namespace svkit
