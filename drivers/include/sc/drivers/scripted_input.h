#pragma once
/// \file scripted_input.h
/// Plays a text file of timed samples, for tests and demonstrations.
///
/// Format (one sample per line, whitespace-separated; '#' starts a comment; blank lines ignored):
///
///     # t_ms   x     y     z     rx    ry    rz    buttons_hex
///     0        0     0     0     0     0     0     0
///     500      0.5   0     0     0     0     0     0x1
///     1500     0     0     0     0     0     0     0
///
/// - t_ms: integer milliseconds after start(), >= 0, non-decreasing;
/// - six axis values, normalised, each within [-1, 1];
/// - buttons: hexadecimal mask (optional 0x prefix), bit n = button n held, at most 8 hex digits.
/// At least one sample is required. The last line ends the script: write it as zeros at the
/// time playback should end.

#include "sc/drivers/input.h"

#include <QElapsedTimer>
#include <QString>

#include <chrono>
#include <optional>
#include <variant>
#include <vector>

class QTimer;

namespace sc::drivers {

/// One line of a script.
struct ScriptStep {
    std::chrono::milliseconds at{0}; ///< time after start()
    std::array<double, 6> axes{};    ///< normalised, within ±1
    std::uint32_t buttons = 0;
    int line = 0;                    ///< 1-based source line
};

/// Why a script was refused.
struct ScriptError {
    int line = 0;      ///< 1-based; 0 for errors not tied to a line (file unreadable, empty script)
    QString message;
    QString source;    ///< file path when loaded from a file
    /// e.g. "demo.txt:4: expected 8 fields (t_ms x y z rx ry rz buttons_hex), got 7" or
    /// "line 4: …" without a source.
    QString text() const;
};

/// Plays a script on a QTimer of the thread it lives in, timed relative to start().
/// Each step is published when its time is reached (never early; late by at most one event-loop
/// turn). When the last step has been published the axes are zeroed and buttons released (a
/// finished script, like a lost device, never leaves a motion standing) and finished() is emitted.
class ScriptedInput final : public InputSource {
    Q_OBJECT
public:
    explicit ScriptedInput(QObject *parent = nullptr);
    ~ScriptedInput() override;

    /// Parses script text; the first bad line is reported with its number.
    static std::variant<std::vector<ScriptStep>, ScriptError> parse(const QString &text);
    /// Reads and parses a file; returns the error, or nothing after the script was loaded.
    std::optional<ScriptError> loadFile(const QString &path);
    /// Replaces the script (stops playback). Steps must be sorted by time (parse() ensures it).
    void setScript(std::vector<ScriptStep> steps);
    const std::vector<ScriptStep> &script() const { return m_steps; }

    /// Starts (or restarts) playback from the first step. Returns false for an empty script.
    bool start();
    /// Stops playback, neutralises the sample; finished() is not emitted.
    void stop();
    bool isPlaying() const { return m_playing; }
    /// Time since start() of the current or last playback.
    std::chrono::milliseconds elapsed() const;

    InputSample latest() const override;
    QString name() const override;
    InputLinkState state() const override;

signals:
    void finished();

private:
    void step();
    void scheduleNext();
    void neutralise();

    std::vector<ScriptStep> m_steps;
    QString m_name = QStringLiteral("Scripted input");
    std::size_t m_next = 0;
    bool m_playing = false;
    QElapsedTimer m_clock;
    QTimer *m_timer = nullptr;
    LatestSample m_latest;
};

} // namespace sc::drivers
