#include "sc/ui/technician_auth.h"

#include <QCryptographicHash>

#include <algorithm>

namespace sc::ui {

TechnicianAuth::TechnicianAuth(const drivers::TechnicianSettings &settings) : m_settings(settings) {}

void TechnicianAuth::setSettings(const drivers::TechnicianSettings &settings)
{
    m_settings = settings;
    m_wrong = 0;
    m_locked = false;
    m_unlocked = false;
}

QString TechnicianAuth::hashPin(const QString &salt, const QString &pin)
{
    const QByteArray digest = QCryptographicHash::hash((salt + pin).toUtf8(), QCryptographicHash::Sha256);
    return QString::fromLatin1(digest.toHex());
}

int TechnicianAuth::secondsLocked(Clock::time_point now) const
{
    if (!m_locked || now >= m_lockedUntil)
        return 0;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(m_lockedUntil - now).count();
    return static_cast<int>((left + 999) / 1000);
}

int TechnicianAuth::attemptsLeft() const
{
    return std::max(0, std::max(1, m_settings.maxAttempts) - m_wrong);
}

TechnicianAuth::Outcome TechnicianAuth::verify(const QString &pin, Clock::time_point now)
{
    if (m_locked) {
        if (now < m_lockedUntil)
            return {Result::Locked, 0, secondsLocked(now)};
        m_locked = false;
        m_wrong = 0;
    }
    if (m_settings.pinSha256.isEmpty())
        return {Result::NotConfigured, attemptsLeft(), 0};

    // Compare every character so that the time taken does not tell how much matched.
    const QByteArray got = hashPin(m_settings.pinSalt, pin).toLatin1();
    const QByteArray want = m_settings.pinSha256.toLower().toLatin1();
    unsigned diff = got.size() == want.size() ? 0u : 1u;
    for (qsizetype i = 0; i < std::min(got.size(), want.size()); ++i)
        diff |= static_cast<unsigned>(got[i] ^ want[i]);
    if (diff == 0 && !pin.isEmpty()) {
        m_wrong = 0;
        m_unlocked = true;
        return {Result::Accepted, attemptsLeft(), 0};
    }
    ++m_wrong;
    m_unlocked = false;
    if (m_wrong >= std::max(1, m_settings.maxAttempts)) {
        m_locked = true;
        m_lockedUntil = now + std::chrono::seconds(std::max(0, m_settings.lockoutS));
        return {Result::Locked, 0, secondsLocked(now)};
    }
    return {Result::Wrong, attemptsLeft(), 0};
}

} // namespace sc::ui
