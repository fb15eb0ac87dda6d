#include "sc/drivers/bounded_file.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace sc::drivers {

namespace {

QString fileKind(mode_t mode)
{
    if (S_ISDIR(mode))
        return QStringLiteral("a directory");
    if (S_ISCHR(mode))
        return QStringLiteral("a character device");
    if (S_ISBLK(mode))
        return QStringLiteral("a block device");
    if (S_ISFIFO(mode))
        return QStringLiteral("a FIFO");
    if (S_ISSOCK(mode))
        return QStringLiteral("a socket");
    return QStringLiteral("not a regular file");
}

struct Fd {
    int fd = -1;
    ~Fd()
    {
        if (fd >= 0)
            ::close(fd);
    }
};

} // namespace

QString describeByteLimit(qint64 bytes)
{
    if (bytes >= (1LL << 20) && bytes % (1LL << 20) == 0)
        return QStringLiteral("%1 MiB").arg(bytes >> 20);
    if (bytes >= 1024 && bytes % 1024 == 0)
        return QStringLiteral("%1 KiB").arg(bytes >> 10);
    return QStringLiteral("%1 bytes").arg(bytes);
}

std::variant<QByteArray, QString> readBoundedFile(const QString &path, qint64 maxBytes)
{
    const QByteArray native = path.toLocal8Bit();
    // O_NONBLOCK: opening a FIFO without a writer must not hang; it is refused below anyway.
    Fd f{::open(native.constData(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY)};
    if (f.fd < 0)
        return QStringLiteral("cannot read %1: %2").arg(path, QString::fromLocal8Bit(std::strerror(errno)));
    struct stat st {};
    if (::fstat(f.fd, &st) != 0)
        return QStringLiteral("cannot read %1: %2").arg(path, QString::fromLocal8Bit(std::strerror(errno)));
    if (!S_ISREG(st.st_mode))
        return QStringLiteral("cannot read %1: %2, not a regular file").arg(path, fileKind(st.st_mode));
    if (st.st_size > maxBytes)
        return QStringLiteral("%1 is larger than %2 (%3 bytes): refused").arg(path, describeByteLimit(maxBytes)).arg(st.st_size);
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
            return QStringLiteral("cannot read %1: %2").arg(path, QString::fromLocal8Bit(std::strerror(errno)));
        }
        if (n == 0)
            break;
        got += n;
    }
    if (got > maxBytes)
        return QStringLiteral("%1 is larger than %2: refused (it grew while being read)").arg(path, describeByteLimit(maxBytes));
    data.resize(got);
    return data;
}

} // namespace sc::drivers
