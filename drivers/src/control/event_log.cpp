#include "sc/drivers/event_log.h"

#include <QDateTime>
#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QJsonDocument>
#include <QJsonValue>

#include <chrono>

namespace sc::drivers {

const char *toString(EventKind kind)
{
    switch (kind) {
    case EventKind::Transition: return "transition";
    case EventKind::Command: return "command";
    case EventKind::Fault: return "fault";
    case EventKind::Operator: return "operator";
    case EventKind::Link: return "link";
    case EventKind::Config: return "config";
    case EventKind::Info: return "info";
    }
    return "info";
}

QByteArray Event::toJsonLine() const
{
    QJsonObject o{
        // An integer, not a double: QJson would print a double near 1e12 as "1e+12".
        {QStringLiteral("mono_ns"), QJsonValue(monotonicNs)},
        {QStringLiteral("wall"), QDateTime::fromMSecsSinceEpoch(wallMs, Qt::UTC).toString(Qt::ISODateWithMs)},
        {QStringLiteral("kind"), QString::fromLatin1(toString(kind))},
        {QStringLiteral("source"), source},
        {QStringLiteral("message"), message},
    };
    if (!data.isEmpty())
        o.insert(QStringLiteral("data"), data);
    return QJsonDocument(o).toJson(QJsonDocument::Compact) + '\n';
}

EventLog::EventLog(QObject *parent) : QObject(parent)
{
    qRegisterMetaType<sc::drivers::Event>();
}

EventLog::~EventLog() = default;

bool EventLog::open(const QString &path, QString *error)
{
    QDir().mkpath(QFileInfo(path).absolutePath());
    auto file = std::make_unique<QFile>(path);
    if (!file->open(QIODevice::WriteOnly | QIODevice::Append)) {
        if (error)
            *error = QStringLiteral("cannot open the event log %1: %2").arg(path, file->errorString());
        return false;
    }
    std::lock_guard lock(m_mutex);
    m_file = std::move(file);
    return true;
}

QString EventLog::path() const
{
    std::lock_guard lock(m_mutex);
    return m_file ? m_file->fileName() : QString();
}

void EventLog::log(EventKind kind, const QString &source, const QString &message, const QJsonObject &data)
{
    logAt(std::chrono::steady_clock::now(), kind, source, message, data);
}

void EventLog::logAt(std::chrono::steady_clock::time_point when, EventKind kind, const QString &source,
                     const QString &message, const QJsonObject &data)
{
    Event e;
    const auto now = std::chrono::steady_clock::now();
    e.monotonicNs = std::chrono::duration_cast<std::chrono::nanoseconds>(when.time_since_epoch()).count();
    // The wall clock of the same instant (the steady clock cannot be converted after a reboot).
    e.wallMs = QDateTime::currentMSecsSinceEpoch()
             - std::chrono::duration_cast<std::chrono::milliseconds>(now - when).count();
    e.kind = kind;
    e.source = source;
    e.message = message;
    e.data = data;
    {
        std::lock_guard lock(m_mutex);
        if (m_file) {
            const QByteArray line = e.toJsonLine();
            // Flushed per line: a crash of the console loses nothing already logged.
            if (m_file->write(line) != line.size() || !m_file->flush())
                ++m_writeErrors;
        }
        m_recent.push_back(e);
        if (m_recent.size() > kRecent)
            m_recent.pop_front();
    }
    emit eventLogged(e);
}

std::deque<Event> EventLog::recent() const
{
    std::lock_guard lock(m_mutex);
    return m_recent;
}

quint64 EventLog::writeErrors() const
{
    std::lock_guard lock(m_mutex);
    return m_writeErrors;
}

} // namespace sc::drivers
