#pragma once
/// \file stats.h
/// Small statistics used by the links, the loop and the benchmarks.

#include <span>
#include <vector>

namespace sc::core {

/// The \a p quantile (0..1, clamped) of \a values by nearest rank (index round(p·(n−1))); 0 for
/// no values. Reorders \a values and allocates nothing: for the control loop's own window.
double percentileInPlace(std::span<double> values, double p);

/// The same on a copy: callers keep their sample windows in order.
double percentile(std::vector<double> values, double p);

} // namespace sc::core
