#pragma once
/// \file input.h
/// What every operator input (3D mouse, keyboard jog, on-screen jog, scripted file) produces:
/// a six-axis sample normalised to ±1 plus a button mask. Mapping (dead band, axis map and
/// inversion, dominant axis) is not applied by the sources; applyInputSettings() does it.
/// See docs/input.md.

#include "sc/drivers/config.h"

#include <QMetaType>
#include <QObject>
#include <QString>

#include <array>
#include <chrono>
#include <cstdint>
#include <mutex>

namespace sc::drivers {

/// Axis indices into InputSample::axes.
enum InputAxis : int { AxisX = 0, AxisY, AxisZ, AxisRx, AxisRy, AxisRz, InputAxisCount };

/// One input state. The last motion value stands until the next event (no decay).
struct InputSample {
    std::chrono::steady_clock::time_point time;  ///< when the source produced this state
    std::array<double, 6> axes{};  ///< x y z rx ry rz, normalised (raw / fullScale), clamped to ±1
    std::uint32_t buttons = 0;     ///< bit n = button n held
    std::uint64_t sequence = 0;    ///< incremented by the source on every change; 0 = never updated
    /// \a time is a live source's (keyboard, jog pad, script): the last sign of life of the thread
    /// it lives on, not a device's event (set by the merged input of the console, docs/input.md).
    bool liveSource = false;

    bool button(int n) const { return n >= 0 && n < 32 && (buttons >> n) & 1U; }
    bool isNeutral() const;        ///< all axes exactly zero
};

/// State of the link between a source and its device.
enum class InputLinkState {
    Disconnected, ///< no device: not started, daemon unreachable, device removed or script over
    Connecting,   ///< an attempt is in progress (socket found, handshake and queries running)
    Connected     ///< samples can arrive
};

QString linkStateName(InputLinkState state); ///< "disconnected", "connecting", "connected"

/// Clamps to [-1, 1] (NaN becomes 0).
double clampUnit(double v);

/// Applies axis map, inversion, dead band and dominant-axis mode to a normalised sample.
/// - output axis i = device axis settings.axisMap[i], negated when settings.axisInvert[i];
///   a map entry outside 0..5 yields 0 on that axis;
/// - dead band d (clamped to 0..0.5): |v| <= d gives 0, else sign(v)·(|v| − d)/(1 − d), so the
///   output is continuous at the edge of the band and still reaches ±1;
/// - dominantAxis: only the largest |v| of x, y, z and the largest of rx, ry, rz are kept (ties:
///   the lower index wins).
/// Buttons, time and sequence pass through. Pure function, no allocation: callable from the
/// control loop.
InputSample applyInputSettings(const InputSample &sample, const InputSettings &settings);

/// A thread-safe holder of the latest sample: writers replace it under a short lock, readers copy.
/// \note The lock is held only for an 80-byte copy; never for I/O.
class LatestSample final {
public:
    InputSample get() const;
    /// Stores \a s with sequence = previous + 1 and returns the stored value.
    InputSample publish(InputSample s);
    /// Zeroes the axes and releases every button (a lost device never leaves a value standing).
    /// Returns false (and changes nothing) when the sample was already neutral; otherwise stores
    /// the neutral sample (sequence + 1), writes it to \a out and the buttons that were held to
    /// \a releasedButtons.
    bool neutralise(InputSample *out = nullptr, std::uint32_t *releasedButtons = nullptr);
    /// Moves the time of the standing sample forward to \a t (never back) without counting a
    /// change (sequence unchanged): the source proved at \a t that the value still stands (the
    /// 3D mouse's daemon answered, docs/input.md). Under the same lock as the value it vouches for.
    void refresh(std::chrono::steady_clock::time_point t);

private:
    mutable std::mutex m_mutex;
    InputSample m_sample;
};

/// Abstract operator input. Implementations: SpaceMouseInput (libspnav), KeyboardJogInput
/// (keyboard and on-screen jog), ScriptedInput (timed file).
/// \note Signals may be emitted from the source's own worker thread (SpaceMouseInput): connect
/// with the default AutoConnection to receive them queued in the receiver's thread.
class InputSource : public QObject {
    Q_OBJECT
public:
    using QObject::QObject;
    ~InputSource() override = default;

    /// The current state, copied. Thread-safe and cheap (the control loop calls it every cycle).
    virtual InputSample latest() const = 0;
    /// Human-readable name, e.g. the device name reported by spacenavd.
    virtual QString name() const = 0;
    virtual InputLinkState state() const = 0;

signals:
    void sampleReceived(const sc::drivers::InputSample &s);
    void buttonChanged(int button, bool pressed);
    void stateChanged(sc::drivers::InputLinkState state, const QString &detail);
};

} // namespace sc::drivers

Q_DECLARE_METATYPE(sc::drivers::InputSample)
Q_DECLARE_METATYPE(sc::drivers::InputLinkState)
