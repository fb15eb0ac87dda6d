// Suite "config": cost of parsing and validating the whole configuration file.
#include "bench.h"

#include "sc/drivers/config.h"

#include <chrono>

namespace {

void benchConfig(sc::bench::Reporter &r)
{
    const QByteArray json = sc::drivers::ConfigStore::defaultsJson();
    constexpr int kRuns = 2000;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < kRuns; ++i) {
        auto result = sc::drivers::ConfigStore::fromJson(json);
        sc::bench::doNotOptimize(result.index());
    }
    const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / kRuns;
    r.figure("parse_validate_us", us, "us");
}

} // namespace

SC_BENCH_SUITE("config", benchConfig);
