#pragma once
/// \file replay_command.h
/// `surgeon-console --replay PATH`: the session review window, or headless `--summary` and
/// `--export-csv FILE [--from S --to S]` for scripts (docs/replay.md).

#include "console_options.h"

#include <QTextStream>

namespace sc::app {

/// Headless review (--summary, --export-csv). Prints the problems found on \a err.
/// \return 0 done; 2 missing or unreadable recording, or one that is truncated or mismatched
///         (the summary and the CSV are still written, of what is readable, and say so).
/// \note Needs a QCoreApplication.
int runReplayHeadless(const ConsoleOptions &options, QTextStream &out, QTextStream &err);

/// The review window until it is closed. \return 0, or 2 when the recording cannot be opened.
/// \note Needs a QApplication.
int runReplayWindow(const ConsoleOptions &options, QTextStream &err);

} // namespace sc::app
