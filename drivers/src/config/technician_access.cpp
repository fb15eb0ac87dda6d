#include "sc/drivers/technician_access.h"

#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QJsonDocument>
#include <QJsonObject>
#include <QSaveFile>

#include <sodium.h>
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace sc::drivers {

namespace {

bool sodiumReady()
{
    static const bool ready = sodium_init() >= 0;
    return ready;
}

qint64 toMs(TechnicianAccess::Clock::time_point t)
{
    return std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count();
}

constexpr qint64 kStateFileMaxBytes = 4096;

} // namespace

QString PinPolicy::defaultPin()
{
    return QStringLiteral("246810");
}

QString PinPolicy::checkNewPin(const QString &pin)
{
    if (pin.size() < kMinDigits)
        return QStringLiteral("the PIN must have at least %1 digits").arg(kMinDigits);
    if (pin.size() > kMaxDigits)
        return QStringLiteral("the PIN must have at most %1 digits").arg(kMaxDigits);
    for (const QChar c : pin)
        if (c < QLatin1Char('0') || c > QLatin1Char('9'))
            return QStringLiteral("the PIN must be digits only");
    if (pin == defaultPin())
        return QStringLiteral("the PIN must not be the default PIN");
    return {};
}

PinCost PinCost::standard()
{
    return {crypto_pwhash_OPSLIMIT_MODERATE, crypto_pwhash_MEMLIMIT_MODERATE};
}

PinCost PinCost::cheapest()
{
    return {crypto_pwhash_OPSLIMIT_MIN, crypto_pwhash_MEMLIMIT_MIN};
}

std::optional<QString> hashPin(const QString &pin, PinCost cost)
{
    if (!sodiumReady())
        return std::nullopt;
    const QByteArray utf8 = pin.toUtf8();
    char out[crypto_pwhash_STRBYTES] = {};
    if (crypto_pwhash_str_alg(out, utf8.constData(), static_cast<unsigned long long>(utf8.size()), cost.opsLimit,
                              cost.memLimitBytes, crypto_pwhash_ALG_ARGON2ID13) != 0)
        return std::nullopt;
    return QString::fromLatin1(out);
}

bool isPinHash(const QString &text)
{
    if (!text.startsWith(QLatin1String("$argon2id$v=19$m=")) || text.size() >= crypto_pwhash_STRBYTES)
        return false;
    // m=…,t=…,p=…$salt$hash: five '$'-separated fields after the leading '$'.
    const QStringList parts = text.split(QLatin1Char('$'));
    if (parts.size() != 6 || parts[4].isEmpty() || parts[5].isEmpty())
        return false;
    for (const QChar c : parts[4] + parts[5])
        if (!(c.isLetterOrNumber() && c.unicode() < 128) && c != QLatin1Char('+') && c != QLatin1Char('/'))
            return false;
    return true;
}

bool verifyPin(const QString &hash, const QString &pin)
{
    if (!sodiumReady() || !isPinHash(hash) || pin.isEmpty())
        return false;
    const QByteArray h = hash.toLatin1();
    const QByteArray p = pin.toUtf8();
    return crypto_pwhash_str_verify(h.constData(), p.constData(), static_cast<unsigned long long>(p.size())) == 0;
}

QStringList securityWarnings(const Config &config)
{
    static const Config shipped = ConfigStore::defaults();
    QStringList out;
    if (config.technician.legacyPinDropped)
        out << QStringLiteral("The technician PIN of this old configuration (SHA-256) was dropped: set a new one with "
                              "surgeon-console --config FILE --set-pin.");
    else if (config.technician.pinHash.isEmpty())
        out << QStringLiteral("No technician PIN is set: the technician screen stays locked. Set one with "
                              "surgeon-console --config FILE --set-pin.");
    else if (config.technician.pinHash == shipped.technician.pinHash)
        out << QStringLiteral("The default technician PIN is in use: change it (Technician → Change PIN) before clinical use.");
    if (config.pico.token == shipped.pico.token)
        out << QStringLiteral("The default Pico token is in use: set pico.token in the configuration and on the Pico.");
    if (config.dds.enabled && config.dds.acceptCommands)
        out << QStringLiteral("DDS remote commands are accepted (dds.accept_commands): DDS has no authentication, any "
                              "program on interface %1 may command the robot once Remote is on (docs/dds.md).")
                   .arg(config.dds.interface);
    return out;
}

TechnicianAccess::TechnicianAccess(TechnicianSettings settings, QString statePath)
    : m_settings(std::move(settings)), m_statePath(std::move(statePath))
{
}

bool TechnicianAccess::usesDefaultPin() const
{
    return !m_settings.pinHash.isEmpty() && m_settings.pinHash == ConfigStore::defaults().technician.pinHash;
}

QString TechnicianAccess::load(Clock::time_point now)
{
    m_wrong = 0;
    m_lockouts = 0;
    m_lockedUntilMs = 0;
    m_lockedForS = 0;
    if (m_statePath.isEmpty() || !QFileInfo::exists(m_statePath))
        return {};
    auto failClosed = [&](const QString &why) {
        m_lockedForS = std::max(1, m_settings.lockoutS);
        m_lockedUntilMs = toMs(now) + 1000LL * m_lockedForS;
        m_lockouts = 1;
        persist();
        return QStringLiteral("technician access state %1 %2: locked for %3 s as a precaution")
            .arg(m_statePath, why)
            .arg(m_lockedForS);
    };
    QFile f(m_statePath);
    if (!QFileInfo(m_statePath).isFile() || !f.open(QIODevice::ReadOnly))
        return failClosed(QStringLiteral("cannot be read"));
    const QByteArray data = f.read(kStateFileMaxBytes + 1);
    if (data.size() > kStateFileMaxBytes)
        return failClosed(QStringLiteral("is too large"));
    QJsonParseError perr{};
    const QJsonObject o = QJsonDocument::fromJson(data, &perr).object();
    const auto isCount = [](const QJsonValue &v, double max) {
        return v.isDouble() && v.toDouble() >= 0 && v.toDouble() <= max && v.toDouble() == std::floor(v.toDouble());
    };
    if (perr.error != QJsonParseError::NoError || !isCount(o.value(QStringLiteral("wrong")), 1000)
        || !isCount(o.value(QStringLiteral("lockouts")), 1000) || !isCount(o.value(QStringLiteral("locked_for_s")), kMaxLockoutS)
        || !isCount(o.value(QStringLiteral("locked_until_ms")), 9.0e15))
        return failClosed(QStringLiteral("is corrupt"));
    m_wrong = o.value(QStringLiteral("wrong")).toInt();
    m_lockouts = o.value(QStringLiteral("lockouts")).toInt();
    m_lockedForS = o.value(QStringLiteral("locked_for_s")).toInt();
    m_lockedUntilMs = static_cast<qint64>(o.value(QStringLiteral("locked_until_ms")).toDouble());
    // A clock set backwards must not lengthen a lock-out beyond its own duration.
    if (m_lockedUntilMs > toMs(now) + 1000LL * m_lockedForS)
        m_lockedUntilMs = toMs(now) + 1000LL * m_lockedForS;
    return {};
}

void TechnicianAccess::persist()
{
    m_persistError.clear();
    if (m_statePath.isEmpty())
        return;
    const QByteArray json = QJsonDocument(QJsonObject{{QStringLiteral("wrong"), m_wrong},
                                                      {QStringLiteral("lockouts"), m_lockouts},
                                                      {QStringLiteral("locked_for_s"), m_lockedForS},
                                                      {QStringLiteral("locked_until_ms"), static_cast<double>(m_lockedUntilMs)}})
                                .toJson(QJsonDocument::Compact);
    QDir().mkpath(QFileInfo(m_statePath).absolutePath());
    QSaveFile out(m_statePath);
    if (!out.open(QIODevice::WriteOnly)) {
        m_persistError = QStringLiteral("cannot write %1: %2").arg(m_statePath, out.errorString());
        return;
    }
    ::fchmod(out.handle(), S_IRUSR | S_IWUSR);
    if (out.write(json) != json.size() || !out.commit())
        m_persistError = QStringLiteral("cannot write %1: %2").arg(m_statePath, out.errorString());
}

int TechnicianAccess::secondsLocked(Clock::time_point now) const
{
    const qint64 left = m_lockedUntilMs - toMs(now);
    if (m_lockedUntilMs == 0 || left <= 0)
        return 0;
    return static_cast<int>(std::min<qint64>((left + 999) / 1000, m_lockedForS));
}

int TechnicianAccess::attemptsLeft() const
{
    return std::max(0, std::max(1, m_settings.maxAttempts) - m_wrong);
}

TechnicianAccess::Outcome TechnicianAccess::recordWrong(Clock::time_point now)
{
    ++m_wrong;
    Outcome o{Result::Wrong, attemptsLeft(), 0, false};
    if (m_wrong >= std::max(1, m_settings.maxAttempts)) {
        // lockoutS, doubled per earlier lock-out since the last good entry, at most 24 h.
        qint64 seconds = std::max(1, m_settings.lockoutS);
        for (int i = 0; i < m_lockouts && seconds < kMaxLockoutS; ++i)
            seconds *= 2;
        m_lockedForS = static_cast<int>(std::min<qint64>(seconds, kMaxLockoutS));
        m_lockedUntilMs = toMs(now) + 1000LL * m_lockedForS;
        ++m_lockouts;
        m_wrong = 0;
        o = {Result::Locked, 0, m_lockedForS, true};
    }
    persist();
    return o;
}

TechnicianAccess::Outcome TechnicianAccess::verify(const QString &pin, Clock::time_point now)
{
    if (const int left = secondsLocked(now); left > 0)
        return {Result::Locked, 0, left, false};
    if (m_settings.pinHash.isEmpty())
        return {Result::NotConfigured, attemptsLeft(), 0, false};
    if (!verifyPin(m_settings.pinHash, pin))
        return recordWrong(now);
    m_wrong = 0;
    m_lockouts = 0;
    m_lockedUntilMs = 0;
    m_lockedForS = 0;
    persist();
    return {Result::Accepted, attemptsLeft(), 0, false};
}

TechnicianAccess::PinChange TechnicianAccess::changePin(const QString &oldPin, const QString &newPin,
                                                        const QString &repeat, Clock::time_point now, PinCost cost)
{
    PinChange change;
    change.check = verify(oldPin, now);
    switch (change.check.result) {
    case Result::Accepted: break;
    case Result::Wrong: change.reason = QStringLiteral("the current PIN is wrong"); return change;
    case Result::Locked: change.reason = QStringLiteral("locked out: too many wrong entries"); return change;
    case Result::NotConfigured: change.reason = QStringLiteral("no PIN is configured"); return change;
    }
    if (newPin != repeat) {
        change.reason = QStringLiteral("the new PIN and its repetition differ");
        return change;
    }
    if (const QString why = PinPolicy::checkNewPin(newPin); !why.isEmpty()) {
        change.reason = why;
        return change;
    }
    if (newPin == oldPin) {
        change.reason = QStringLiteral("the new PIN is the current one");
        return change;
    }
    const auto hash = hashPin(newPin, cost);
    if (!hash) {
        change.reason = QStringLiteral("the PIN could not be hashed (libsodium: out of memory?)");
        return change;
    }
    change.ok = true;
    change.newHash = *hash;
    return change;
}

QString TechnicianAccess::reset()
{
    m_wrong = 0;
    m_lockouts = 0;
    m_lockedUntilMs = 0;
    m_lockedForS = 0;
    persist();
    return m_persistError;
}

} // namespace sc::drivers
