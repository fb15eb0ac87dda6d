#include "sc/core/stats.h"

#include <algorithm>
#include <cstddef>

namespace sc::core {

double percentileInPlace(std::span<double> values, double p)
{
    if (values.empty())
        return 0.0;
    const double rank = std::clamp(p, 0.0, 1.0) * static_cast<double>(values.size() - 1);
    const auto k = std::min(values.size() - 1, static_cast<std::size_t>(rank + 0.5));
    std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
    return values[k];
}

double percentile(std::vector<double> values, double p)
{
    return percentileInPlace(values, p);
}

} // namespace sc::core
