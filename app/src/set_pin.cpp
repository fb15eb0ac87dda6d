#include "set_pin.h"

#include "sc/drivers/config.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/technician_access.h"

#include <QDateTime>
#include <QDir>

#include <termios.h>
#include <unistd.h>

#include <cstring>
#include <optional>

namespace sc::app {

namespace {

/// Echo off on a terminal for as long as it lives.
class NoEcho {
public:
    explicit NoEcho(std::FILE *in) : m_fd(::fileno(in))
    {
        if (m_fd < 0 || !::isatty(m_fd) || ::tcgetattr(m_fd, &m_saved) != 0)
            return;
        termios quiet = m_saved;
        quiet.c_lflag &= static_cast<tcflag_t>(~ECHO);
        quiet.c_lflag |= ECHONL;
        m_active = ::tcsetattr(m_fd, TCSAFLUSH, &quiet) == 0;
    }
    ~NoEcho()
    {
        if (m_active)
            ::tcsetattr(m_fd, TCSAFLUSH, &m_saved);
    }
    NoEcho(const NoEcho &) = delete;
    NoEcho &operator=(const NoEcho &) = delete;

private:
    int m_fd = -1;
    termios m_saved{};
    bool m_active = false;
};

/// One line of at most 64 characters, without its newline; nothing at end of input or when longer.
std::optional<QString> readLine(std::FILE *in, bool *tooLong)
{
    char buf[66] = {};
    if (!std::fgets(buf, sizeof buf, in))
        return std::nullopt;
    std::size_t n = std::strlen(buf);
    if (n > 0 && buf[n - 1] == '\n')
        buf[--n] = '\0';
    else if (n == sizeof buf - 1) {
        *tooLong = true;
        int c = 0;
        while ((c = std::fgetc(in)) != EOF && c != '\n') {
        }
    }
    if (n > 0 && buf[n - 1] == '\r')
        buf[--n] = '\0';
    const QString line = QString::fromUtf8(buf, static_cast<qsizetype>(n));
    std::memset(buf, 0, sizeof buf);
    return line;
}

} // namespace

int runSetPin(const QString &configPath, const QString &dataDir, std::FILE *in, QTextStream &err)
{
    auto fail = [&](const QString &why) {
        err << "surgeon-console --set-pin: " << why << "\n";
        err.flush();
        return 2;
    };
    auto loaded = drivers::ConfigStore::load(configPath);
    if (const auto *e = std::get_if<drivers::ConfigError>(&loaded))
        return fail(QStringLiteral("configuration %1 refused: %2").arg(configPath, e->message()));
    drivers::Config config = std::get<drivers::Config>(loaded);

    std::optional<QString> first, second;
    bool tooLong = false;
    {
        const NoEcho quiet(in);
        err << QStringLiteral("New technician PIN (%1 to %2 digits): ").arg(drivers::PinPolicy::kMinDigits).arg(drivers::PinPolicy::kMaxDigits);
        err.flush();
        first = readLine(in, &tooLong);
        err << "New technician PIN again: ";
        err.flush();
        second = readLine(in, &tooLong);
    }
    err << "\n";
    if (tooLong)
        return fail(QStringLiteral("the PIN must have at most %1 digits").arg(drivers::PinPolicy::kMaxDigits));
    if (!first || !second)
        return fail(QStringLiteral("the PIN must be typed twice (end of input)"));
    if (*first != *second)
        return fail(QStringLiteral("the two PINs differ: nothing changed"));
    if (const QString why = drivers::PinPolicy::checkNewPin(*first); !why.isEmpty())
        return fail(why + QStringLiteral(": nothing changed"));
    const auto hash = drivers::hashPin(*first);
    if (!hash)
        return fail(QStringLiteral("the PIN could not be hashed (libsodium: out of memory?): nothing changed"));

    config.technician.pinHash = *hash;
    config.technician.legacyPinDropped = false;
    config.revision += 1;
    if (const auto e = drivers::ConfigStore::save(configPath, config))
        return fail(QStringLiteral("not saved: %1").arg(e->message()));

    drivers::TechnicianAccess access(config.technician, QDir(dataDir).filePath(QStringLiteral("technician-access.json")));
    const QString resetError = access.reset();
    drivers::EventLog log;
    QString logError;
    const QString logPath = QDir(dataDir).filePath(
        QStringLiteral("events-%1.jsonl").arg(QDateTime::currentDateTime().toString(QStringLiteral("yyyyMMdd-HHmmss"))));
    if (log.open(logPath, &logError))
        log.log(drivers::EventKind::Config, QStringLiteral("technician"),
                QStringLiteral("technician PIN changed with --set-pin; lock-out cleared"),
                QJsonObject{{QStringLiteral("revision"), config.revision}, {QStringLiteral("path"), configPath}});
    err << QStringLiteral("Technician PIN set in %1 (revision %2).\n").arg(configPath).arg(config.revision);
    if (!resetError.isEmpty())
        err << QStringLiteral("warning: the lock-out could not be cleared: %1\n").arg(resetError);
    if (!logError.isEmpty())
        err << QStringLiteral("warning: the change was not logged: %1\n").arg(logError);
    err.flush();
    return 0;
}

} // namespace sc::app
