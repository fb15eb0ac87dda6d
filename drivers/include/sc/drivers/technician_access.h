#pragma once
/// \file technician_access.h
/// The technician PIN: hashed with libsodium's crypto_pwhash (Argon2id, a random salt per hash,
/// the cost parameters stored in the hash string), and a lock-out that survives restarts
/// (a small state file in the data directory). No widgets and no clock of its own: time is passed
/// in, so the policy is testable without waiting. See docs/configuration.md, "Technician PIN".

#include "sc/drivers/config.h"

#include <QString>
#include <QStringList>

#include <chrono>
#include <cstddef>
#include <optional>

namespace sc::drivers {

/// The PIN rules, one definition for the screen, --set-pin and the tests.
struct PinPolicy {
    static constexpr int kMinDigits = 6;
    static constexpr int kMaxDigits = 12;
    /// The PIN the shipped configuration carries (documented; the console warns while it is in use).
    static QString defaultPin();
    /// Why \a pin cannot be a new PIN ("" when it can): digits only, kMinDigits..kMaxDigits, not the default.
    static QString checkNewPin(const QString &pin);
};

/// Argon2id cost. standard() is what the console writes (libsodium's MODERATE: 3 passes over
/// 256 MiB, about 0.8 s here); cheapest() exists for tests that hash many PINs.
struct PinCost {
    unsigned long long opsLimit = 0;
    std::size_t memLimitBytes = 0;
    static PinCost standard();
    static PinCost cheapest();
};

/// crypto_pwhash_str of the PIN: "$argon2id$v=19$m=…,t=…,p=1$salt$hash". Nothing on failure
/// (libsodium could not initialise or allocate the memory).
std::optional<QString> hashPin(const QString &pin, PinCost cost = PinCost::standard());
/// True when \a pin matches \a hash (constant-time; false for a malformed hash).
bool verifyPin(const QString &hash, const QString &pin);
/// True when \a text has the form of an Argon2id hash string this console can verify.
bool isPinHash(const QString &text);

/// What in \a config is not fit for clinical use, in words for the status panel: the default PIN
/// or the default Pico token still in use, no PIN at all. Empty when none.
QStringList securityWarnings(const Config &config);

/// Wrong entries, lock-out and their persistence. The lock-out after maxAttempts wrong entries
/// lasts lockoutS, doubled for every further lock-out without a good entry in between (capped
/// at 24 h); a good entry clears everything. Each change is written at once (atomically, mode
/// 0600) to the state file, so a restart neither clears the count nor ends a lock-out. A state
/// file that cannot be read is treated as a fresh lock-out (fail closed) and says so.
/// One call at a time: the screen runs verify() on a worker thread and waits for it.
class TechnicianAccess final {
public:
    using Clock = std::chrono::system_clock;
    static constexpr int kMaxLockoutS = 24 * 3600;

    enum class Result {
        Accepted,      ///< right PIN
        Wrong,         ///< wrong PIN; attemptsLeft more before the lock-out
        Locked,        ///< locked out (now, or by this entry); secondsLeft until another try
        NotConfigured, ///< no PIN hash configured: nothing unlocks
    };
    struct Outcome {
        Result result = Result::Wrong;
        int attemptsLeft = 0;
        int secondsLeft = 0;
        bool lockedNow = false; ///< this entry started the lock-out
    };
    struct PinChange {
        bool ok = false;
        QString reason;   ///< why not (ok false)
        QString newHash;  ///< the hash to store (ok true)
        Outcome check;    ///< the old PIN's outcome
    };

    /// \a statePath: the persistent state file; empty keeps the state in memory only.
    explicit TechnicianAccess(TechnicianSettings settings = {}, QString statePath = {});

    /// Replaces the settings (the count and lock-out are kept: they belong to the console).
    void setSettings(const TechnicianSettings &settings) { m_settings = settings; }
    const TechnicianSettings &settings() const { return m_settings; }
    QString statePath() const { return m_statePath; }

    /// Reads the state file. Returns a warning ("" when fine), e.g. a corrupt file, which locks.
    QString load(Clock::time_point now);

    /// Checks \a pin at \a now (slow: one Argon2id verification, unless locked or not configured).
    Outcome verify(const QString &pin, Clock::time_point now);
    /// Checks \a oldPin like verify(), then the new PIN (policy, typed twice the same, not the old
    /// one) and hashes it with \a cost. Nothing is stored here: the caller saves the configuration.
    PinChange changePin(const QString &oldPin, const QString &newPin, const QString &repeat,
                        Clock::time_point now, PinCost cost = PinCost::standard());
    /// Clears the count and any lock-out (a new PIN was set with --set-pin).
    QString reset();

    int secondsLocked(Clock::time_point now) const;
    int attemptsLeft() const;
    int lockouts() const { return m_lockouts; }
    /// The last persistence error ("" when the state file is up to date).
    QString persistError() const { return m_persistError; }

    /// True when the configured hash is the shipped default's (the default PIN is in use).
    bool usesDefaultPin() const;

private:
    Outcome recordWrong(Clock::time_point now);
    void persist();

    TechnicianSettings m_settings;
    QString m_statePath;
    int m_wrong = 0;
    int m_lockouts = 0;
    qint64 m_lockedUntilMs = 0; ///< wall clock [ms since the epoch]; 0: not locked
    int m_lockedForS = 0;       ///< length of the current lock-out (bounds a clock set backwards)
    QString m_persistError;
};

} // namespace sc::drivers
