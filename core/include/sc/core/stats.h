#pragma once
/// \file stats.h
/// Small statistics used by the links, the loop and the benchmarks.

#include <vector>

namespace sc::core {

/// The \a p quantile (0..1, clamped) of \a values by nearest rank; 0 for no values.
/// Takes a copy: callers keep their sample windows in order.
double percentile(std::vector<double> values, double p);

} // namespace sc::core
