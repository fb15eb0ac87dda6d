// surgeon-bench SUITE… — prints {"suite","figure","value","unit"} JSON lines on stdout.
#include "bench.h"

#include <QCoreApplication>

#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace sc::bench {

namespace {
std::map<std::string, SuiteFn> &registry()
{
    static std::map<std::string, SuiteFn> suites;
    return suites;
}
} // namespace

SuiteRegistrar::SuiteRegistrar(const char *name, SuiteFn fn)
{
    registry()[name] = fn;
}

void Reporter::figure(const std::string &name, double value, const std::string &unit)
{
    std::printf("{\"suite\": \"%s\", \"figure\": \"%s\", \"value\": %.6g, \"unit\": \"%s\"}\n", m_suite.c_str(),
                name.c_str(), value, unit.c_str());
    std::fflush(stdout);
    std::fprintf(stderr, "  %-8s %-40s %14.4f %s\n", m_suite.c_str(), name.c_str(), value, unit.c_str());
}

} // namespace sc::bench

int main(int argc, char *argv[])
{
    QCoreApplication app(argc, argv); // some suites run Qt event loops and sockets
    auto &suites = sc::bench::registry();
    std::vector<std::string> wanted;
    for (int i = 1; i < argc; ++i)
        wanted.emplace_back(argv[i]);
    if (wanted.empty() || wanted[0] == "--help" || wanted[0] == "-h") {
        std::fprintf(stderr, "usage: surgeon-bench SUITE… | all\nsuites:");
        for (const auto &[name, fn] : suites)
            std::fprintf(stderr, " %s", name.c_str());
        std::fprintf(stderr, "\n");
        return wanted.empty() ? 2 : 0;
    }
    if (wanted.size() == 1 && wanted[0] == "all") {
        wanted.clear();
        for (const auto &[name, fn] : suites)
            wanted.push_back(name);
    }
    for (const auto &name : wanted) {
        if (!suites.count(name)) {
            std::fprintf(stderr, "surgeon-bench: unknown suite '%s'\n", name.c_str());
            return 2;
        }
    }
    for (const auto &name : wanted) {
        std::fprintf(stderr, "suite %s\n", name.c_str());
        sc::bench::Reporter reporter(name);
        suites[name](reporter);
    }
    return 0;
}
