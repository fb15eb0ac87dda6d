#pragma once
/// \file technician_auth.h
/// The technician PIN check: salted SHA-256, a count of wrong entries and a lock-out. No widgets
/// and no clock of its own (time is passed in), so it is testable without waiting.

#include "sc/drivers/config.h"

#include <QString>

#include <chrono>

namespace sc::ui {

class TechnicianAuth final {
public:
    using Clock = std::chrono::steady_clock;

    enum class Result {
        Accepted,      ///< right PIN: unlocked
        Wrong,         ///< wrong PIN; attemptsLeft more before the lock-out
        Locked,        ///< locked out; secondsLeft until another try is accepted
        NotConfigured, ///< no PIN hash configured: nothing unlocks
    };
    struct Outcome {
        Result result = Result::Wrong;
        int attemptsLeft = 0; ///< wrong entries left before the lock-out
        int secondsLeft = 0;  ///< lock-out remaining [s], rounded up
    };

    explicit TechnicianAuth(const drivers::TechnicianSettings &settings = {});

    /// Replaces the settings; resets the attempt count, the lock-out and logs out.
    void setSettings(const drivers::TechnicianSettings &settings);
    const drivers::TechnicianSettings &settings() const { return m_settings; }

    /// Checks \a pin at time \a now. After maxAttempts wrong entries every entry (even the right
    /// one) is refused for lockoutS seconds; the count restarts after the lock-out.
    Outcome verify(const QString &pin, Clock::time_point now);

    bool isUnlocked() const { return m_unlocked; }
    void logout() { m_unlocked = false; }

    /// Lock-out remaining at \a now [s], rounded up; 0 when not locked.
    int secondsLocked(Clock::time_point now) const;
    int attemptsLeft() const;

    /// Lower-case hex SHA-256 of the salt text followed by the PIN text (UTF-8).
    static QString hashPin(const QString &salt, const QString &pin);

private:
    drivers::TechnicianSettings m_settings;
    int m_wrong = 0;
    bool m_unlocked = false;
    bool m_locked = false;
    Clock::time_point m_lockedUntil{};
};

} // namespace sc::ui
