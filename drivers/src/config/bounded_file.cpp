#include "sc/drivers/bounded_file.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace sc::drivers {

namespace {

struct Fd {
    int fd = -1;
    ~Fd()
    {
        if (fd >= 0)
            ::close(fd);
    }
};

FileRefusal systemRefusal(int error)
{
    return {FileRefusal::Reason::System, error, 0, 0};
}

/// The refusal of a file \a st describes, if it is one.
std::optional<FileRefusal> refusalOf(const struct stat &st, qint64 maxBytes)
{
    if (!S_ISREG(st.st_mode))
        return FileRefusal{FileRefusal::Reason::NotRegular, 0, static_cast<unsigned>(st.st_mode), 0};
    if (st.st_size > maxBytes)
        return FileRefusal{FileRefusal::Reason::TooLarge, 0, 0, static_cast<qint64>(st.st_size)};
    return std::nullopt;
}

} // namespace

QString describeFileKind(unsigned mode)
{
    if (S_ISDIR(mode))
        return QStringLiteral("a directory");
    if (S_ISFIFO(mode))
        return QStringLiteral("a FIFO (named pipe)");
    if (S_ISCHR(mode))
        return QStringLiteral("a character device");
    if (S_ISBLK(mode))
        return QStringLiteral("a block device");
    if (S_ISSOCK(mode))
        return QStringLiteral("a socket");
    return QStringLiteral("a special file");
}

QString describeByteLimit(qint64 bytes)
{
    if (bytes >= (1LL << 20) && bytes % (1LL << 20) == 0)
        return QStringLiteral("%1 MiB").arg(bytes >> 20);
    if (bytes >= 1024 && bytes % 1024 == 0)
        return QStringLiteral("%1 KiB").arg(bytes >> 10);
    return QStringLiteral("%1 bytes").arg(bytes);
}

std::variant<QByteArray, FileRefusal> readRegularFile(const QString &path, qint64 maxBytes)
{
    const QByteArray native = path.toLocal8Bit();
    struct stat st {};
    if (::stat(native.constData(), &st) != 0)
        return systemRefusal(errno);
    if (const auto refused = refusalOf(st, maxBytes))
        return *refused;
    // O_NONBLOCK: should the path have become a FIFO since the look, the open must not hang.
    Fd f{::open(native.constData(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY)};
    if (f.fd < 0)
        return systemRefusal(errno);
    if (::fstat(f.fd, &st) != 0)
        return systemRefusal(errno);
    if (const auto refused = refusalOf(st, maxBytes))
        return *refused;
    QByteArray data;
    data.resize(static_cast<qsizetype>(st.st_size) + 1);
    qsizetype got = 0;
    while (got <= maxBytes) {
        if (got == data.size())
            data.resize(std::min<qsizetype>(data.size() * 2, maxBytes + 1));
        const ssize_t n = ::read(f.fd, data.data() + got, static_cast<size_t>(data.size() - got));
        if (n < 0) {
            if (errno == EINTR)
                continue;
            return systemRefusal(errno);
        }
        if (n == 0)
            break;
        got += n;
    }
    if (got > maxBytes)
        return FileRefusal{FileRefusal::Reason::Grew, 0, 0, got};
    data.resize(got);
    return data;
}

std::variant<QByteArray, QString> readBoundedFile(const QString &path, qint64 maxBytes)
{
    auto content = readRegularFile(path, maxBytes);
    if (auto *data = std::get_if<QByteArray>(&content))
        return std::move(*data);
    const FileRefusal &r = std::get<FileRefusal>(content);
    switch (r.reason) {
    case FileRefusal::Reason::System:
        return QStringLiteral("cannot read %1: %2").arg(path, QString::fromLocal8Bit(std::strerror(r.error)));
    case FileRefusal::Reason::NotRegular:
        return QStringLiteral("cannot read %1: %2, not a regular file").arg(path, describeFileKind(r.mode));
    case FileRefusal::Reason::TooLarge:
        return QStringLiteral("%1 is larger than %2 (%3 bytes): refused").arg(path, describeByteLimit(maxBytes)).arg(r.size);
    case FileRefusal::Reason::Grew:
        break;
    }
    return QStringLiteral("%1 is larger than %2: refused (it grew while being read)").arg(path, describeByteLimit(maxBytes));
}

} // namespace sc::drivers
