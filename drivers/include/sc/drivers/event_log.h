#pragma once
/// \file event_log.h
/// The event log: append-only JSON lines, one per event, with monotonic and wall-clock time,
/// flushed per line so a crash loses nothing. Thread-safe: the control loop and the GUI both log.

#include <QJsonObject>
#include <QObject>
#include <QString>

#include <chrono>
#include <deque>
#include <memory>
#include <mutex>

class QFile;

namespace sc::drivers {

enum class EventKind { Transition, Command, Fault, Operator, Link, Config, Info };
const char *toString(EventKind kind);

struct Event {
    /// When it happened: std::chrono::steady_clock (CLOCK_MONOTONIC, since boot) [ns] — the
    /// clock of the recorder's sidecar `capture_ns` (docs/replay.md).
    qint64 monotonicNs = 0;
    qint64 wallMs = 0;       ///< ms since the Unix epoch, UTC
    EventKind kind = EventKind::Info;
    QString source;          ///< "supervisor", "plc", "pico", "operator", …
    QString message;         ///< plain words
    QJsonObject data;        ///< details (state names, codes, values)
    QByteArray toJsonLine() const;
};

class EventLog final : public QObject {
    Q_OBJECT
public:
    explicit EventLog(QObject *parent = nullptr);
    ~EventLog() override;

    /// Opens (appends to) \a path; creates its directory. Without a file, events are kept in memory only.
    bool open(const QString &path, QString *error = nullptr);
    QString path() const;

    /// Logs one event; safe from any thread. Write errors are counted, never thrown.
    void log(EventKind kind, const QString &source, const QString &message, const QJsonObject &data = {});
    /// Logs one event that happened at \a when (steady clock), e.g. in a control cycle whose event
    /// is written later by the reporter thread: the log keeps the instant of the event, not of
    /// the writing, so that a replay puts its marker on the right video frame.
    void logAt(std::chrono::steady_clock::time_point when, EventKind kind, const QString &source, const QString &message,
               const QJsonObject &data = {});

    /// The most recent events (at most kRecent), oldest first.
    std::deque<Event> recent() const;
    quint64 writeErrors() const;

    static constexpr std::size_t kRecent = 2000;

signals:
    /// Emitted for every event (queued to receivers on other threads).
    void eventLogged(const sc::drivers::Event &event);

private:
    mutable std::mutex m_mutex;
    std::unique_ptr<QFile> m_file;
    std::deque<Event> m_recent;
    quint64 m_writeErrors = 0;
};

} // namespace sc::drivers

Q_DECLARE_METATYPE(sc::drivers::Event)
