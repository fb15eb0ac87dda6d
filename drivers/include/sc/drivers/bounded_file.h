#pragma once
/// \file bounded_file.h
/// Reading a file the user names (a configuration, a scenario) without trusting it: regular files
/// only (never a device, a FIFO or a directory, which are not even opened), at most a given size,
/// and never more read than that even if the file grows meanwhile.

#include <QByteArray>
#include <QString>

#include <variant>

namespace sc::drivers {

/// Why readRegularFile() did not read a file; each caller words it for its own messages.
struct FileRefusal {
    enum class Reason {
        System,     ///< stat, open or read failed: `error` is the errno
        NotRegular, ///< a directory, a FIFO, a device, a socket: `mode` is its st_mode
        TooLarge,   ///< larger than the limit: `size` is what stat said
        Grew,       ///< within the limit when looked at, beyond it while being read
    };
    Reason reason = Reason::System;
    int error = 0;
    unsigned mode = 0;
    qint64 size = 0;
};

/// The whole content of the regular file \a path when it holds at most \a maxBytes. Looks
/// before opening (a FIFO would block the open, a device may act on being opened), then opens
/// without blocking and checks again on the descriptor (the path may have been replaced).
std::variant<QByteArray, FileRefusal> readRegularFile(const QString &path, qint64 maxBytes);

/// readRegularFile() with the reason in words that name the file ("cannot read FILE: …",
/// "FILE is larger than 1 MiB (… bytes): refused").
std::variant<QByteArray, QString> readBoundedFile(const QString &path, qint64 maxBytes);

/// What a file that is not a regular one is, from its st_mode: "a directory", "a FIFO (named
/// pipe)", "a character device", "a block device", "a socket", "a special file".
QString describeFileKind(unsigned mode);

/// "1 MiB", "16 MiB", "512 KiB": a size limit as the messages show it.
QString describeByteLimit(qint64 bytes);

} // namespace sc::drivers
