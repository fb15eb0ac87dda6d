#pragma once
/// \file set_pin.h
/// `surgeon-console --config FILE --set-pin`: sets the technician PIN from the command line
/// (the way back in when it is forgotten; whoever may write the configuration file may do it).

#include <QString>
#include <QTextStream>

#include <cstdio>

namespace sc::app {

/// Reads the new PIN twice from \a in (echo off when it is a terminal), checks it against the
/// PIN rules, stores its Argon2id hash in \a configPath (atomically, mode 0600), clears the
/// lock-out kept in \a dataDir and logs the change there (never the PIN). Prompts and errors go
/// to \a err. Returns 0, or 2 with the reason (bad configuration, PINs differ, too short, …).
int runSetPin(const QString &configPath, const QString &dataDir, std::FILE *in, QTextStream &err);

} // namespace sc::app
