#pragma once
/// \file bounded_file.h
/// Reading a file the user names (a configuration, a scenario) without trusting it: regular files
/// only (never a device, a FIFO or a directory), at most a given size, and never more read than
/// that even if the file grows meanwhile.

#include <QByteArray>
#include <QString>

#include <variant>

namespace sc::drivers {

/// The whole content of the regular file \a path when it holds at most \a maxBytes; otherwise
/// the reason, in words that name the file ("cannot read FILE: …", "FILE is larger than 1 MiB").
std::variant<QByteArray, QString> readBoundedFile(const QString &path, qint64 maxBytes);

/// "1 MiB", "16 MiB", "512 KiB": a size limit as the messages show it.
QString describeByteLimit(qint64 bytes);

} // namespace sc::drivers
