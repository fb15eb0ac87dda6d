#pragma once
/// \file startup.h
/// Turns the command line into a validated configuration.

#include "console_options.h"

#include "sc/drivers/config.h"

#include <variant>

namespace sc::app {

/// Loads the configuration named by the options (or the built-in defaults) and applies the
/// command-line overrides (--plc, --pico, --camera, --simulate's synthetic camera).
/// Returns the configuration or a message saying what is wrong.
std::variant<drivers::Config, QString> resolveConfig(const ConsoleOptions &options);

} // namespace sc::app
