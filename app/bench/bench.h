#pragma once
/// \file bench.h
/// surgeon-bench: suites register themselves with SC_BENCH_SUITE; each reports figures that are
/// printed as one JSON object per line on stdout and as a table on stderr.

#include <string>

namespace sc::bench {

class Reporter {
public:
    explicit Reporter(std::string suite) : m_suite(std::move(suite)) {}
    /// One measured figure, e.g. figure("igm_ns", 42.0, "ns").
    void figure(const std::string &name, double value, const std::string &unit);
private:
    std::string m_suite;
};

using SuiteFn = void (*)(Reporter &);

struct SuiteRegistrar {
    SuiteRegistrar(const char *name, SuiteFn fn);
};

/// Keeps a value alive so the optimiser cannot remove the computation that produced it.
template <typename T> inline void doNotOptimize(const T &value)
{
    asm volatile("" : : "r,m"(value) : "memory");
}

} // namespace sc::bench

#define SC_BENCH_SUITE(name, fn) static const ::sc::bench::SuiteRegistrar sc_bench_registrar_##fn(name, fn)
