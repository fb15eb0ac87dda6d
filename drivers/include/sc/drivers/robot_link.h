#pragma once
/// \file robot_link.h
/// The two link contracts the control loop drives: RobotLink for the robot structure (the PLC,
/// ICD-PLC v1) and WristLink for the instrument's wrist (the Pico, ICD-PICO v1). PlcClient and
/// PicoClient implement them; tests implement them too (a link the test controls at a fixed dt).
///
/// Lifecycle, the same for both (the ros2_control hardware-interface shape):
///
///     Unconfigured ──configure()──▶ Inactive ──activate()──▶ Active
///          ▲                          ▲  │                     │
///          └──────── (error) ─────────┘  └─────deactivate()────┘
///
/// - **Unconfigured**: constructed; settings not checked; nothing open.
/// - **Inactive**: settings checked (ranges, token, endpoint); nothing open, nothing sent.
/// - **Active**: connecting or connected; the link reads the device and accepts commands. Whether
///   data flows is the LinkState in status(), not the lifecycle: an Active link may be Lost and
///   reconnecting.
/// deactivate() closes the connection: the device's watchdog then stops it (the PLC drops ENABLE
/// after WATCHDOG_MS, the Pico stops its motors when the session ends).
///
/// Rules for the loop-facing calls (status(), execute(), nextOutcome()): thread-safe, never block
/// on the network, never wait for the GUI. status(), nextOutcome() and the per-cycle commands
/// (levels, stream targets) allocate nothing; a queued command (ENABLE, HOME, MOVE, RESET, a Pico
/// command) may allocate in the client's queue — rare, operator-paced, never per cycle. A
/// command's result is [[nodiscard]]: the loop feeds every refusal back into its cycle.

#include "sc/core/control_cycle.h"

#include <QString>

#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace sc::drivers {

enum class LinkLifecycle : std::uint8_t { Unconfigured, Inactive, Active };
const char *describe(LinkLifecycle lifecycle);

/// The immediate result of a call: accepted (queued or done) or refused with the reason.
struct [[nodiscard]] LinkResult {
    bool ok = true;
    std::uint16_t code = 0;  ///< the device's code (CMD_RESULT, Modbus exception, ICD-PICO error)
    std::uint32_t id = 0;    ///< the command's wire id when queued (CMD_SEQ, Pico seq)
    core::ReasonText reason; ///< when refused
    static LinkResult accepted(std::uint32_t id = 0)
    {
        LinkResult r;
        r.id = id;
        return r;
    }
    static LinkResult refused(std::string_view why, std::uint16_t code = 0)
    {
        LinkResult r;
        r.ok = false;
        r.code = code;
        r.reason.assign(why);
        return r;
    }
};

/// What the GUI shows of a link beyond its status (allocates; never called by the loop thread).
struct LinkDetail {
    QString reason;       ///< why not up; the device name when up
    double rttMs = 0.0;   ///< last round trip [ms]
    double ageMs = 0.0;   ///< age of the newest data [ms]
    QString faultText;    ///< the device's current fault code in words ("" without fault)
};

/// The robot structure's link (ICD-PLC v1).
class RobotLink {
public:
    virtual ~RobotLink() = default;

    [[nodiscard]] virtual LinkResult configure() = 0;
    [[nodiscard]] virtual LinkResult activate() = 0;
    virtual void deactivate() = 0;
    virtual LinkLifecycle lifecycle() const = 0;

    /// The newest decoded status, with its age at \a now. Allocation-free.
    virtual core::RobotLinkStatus status(std::chrono::steady_clock::time_point now) const = 0;
    /// Executes one command: levels at once, commands queued (their answer comes later through
    /// nextOutcome()).
    [[nodiscard]] virtual LinkResult execute(const core::RobotOp &op) = 0;
    /// The next late answer of a command (a PLC CMD_RESULT, a timeout, a lost link): false when
    /// there is none. Allocation-free.
    virtual bool nextOutcome(core::CommandOutcome &out) = 0;
    /// For the GUI.
    virtual LinkDetail detail() const = 0;
};

/// The instrument wrist's link (ICD-PICO v1).
class WristLink {
public:
    virtual ~WristLink() = default;

    [[nodiscard]] virtual LinkResult configure() = 0;
    [[nodiscard]] virtual LinkResult activate() = 0;
    virtual void deactivate() = 0;
    virtual LinkLifecycle lifecycle() const = 0;

    virtual core::WristLinkStatus status(std::chrono::steady_clock::time_point now) const = 0;
    [[nodiscard]] virtual LinkResult execute(const core::WristOp &op) = 0;
    virtual bool nextOutcome(core::CommandOutcome &out) = 0;
    virtual LinkDetail detail() const = 0;
};

/// A bounded single-producer single-consumer ring, lock-free: one thread pushes, one pops.
/// A push to a full ring fails (the caller counts it); nothing ever blocks or allocates.
template <typename T, std::size_t N>
class SpscRing {
    static_assert((N & (N - 1)) == 0, "N must be a power of two");

public:
    bool push(const T &v)
    {
        const std::size_t head = m_head.load(std::memory_order_relaxed);
        if (head - m_tail.load(std::memory_order_acquire) == N)
            return false;
        m_items[head & (N - 1)] = v;
        m_head.store(head + 1, std::memory_order_release);
        return true;
    }
    bool pop(T &out)
    {
        const std::size_t tail = m_tail.load(std::memory_order_relaxed);
        if (tail == m_head.load(std::memory_order_acquire))
            return false;
        out = m_items[tail & (N - 1)];
        m_tail.store(tail + 1, std::memory_order_release);
        return true;
    }

private:
    std::array<T, N> m_items{};
    alignas(64) std::atomic<std::size_t> m_head{0};
    alignas(64) std::atomic<std::size_t> m_tail{0};
};

/// A bounded multi-producer multi-consumer queue, lock-free (D. Vyukov's sequence-numbered
/// ring): the GUI, the scenario runner and the validation push requests, the loop pops them.
template <typename T, std::size_t N>
class MpmcQueue {
    static_assert((N & (N - 1)) == 0, "N must be a power of two");

public:
    MpmcQueue()
    {
        for (std::size_t i = 0; i < N; ++i)
            m_cells[i].seq.store(i, std::memory_order_relaxed);
    }
    bool push(const T &v)
    {
        std::size_t pos = m_enqueue.load(std::memory_order_relaxed);
        for (;;) {
            Cell &c = m_cells[pos & (N - 1)];
            const std::size_t seq = c.seq.load(std::memory_order_acquire);
            const auto diff = static_cast<std::ptrdiff_t>(seq) - static_cast<std::ptrdiff_t>(pos);
            if (diff == 0) {
                if (m_enqueue.compare_exchange_weak(pos, pos + 1, std::memory_order_relaxed)) {
                    c.value = v;
                    c.seq.store(pos + 1, std::memory_order_release);
                    return true;
                }
            } else if (diff < 0) {
                return false; // full
            } else {
                pos = m_enqueue.load(std::memory_order_relaxed);
            }
        }
    }
    bool pop(T &out)
    {
        std::size_t pos = m_dequeue.load(std::memory_order_relaxed);
        for (;;) {
            Cell &c = m_cells[pos & (N - 1)];
            const std::size_t seq = c.seq.load(std::memory_order_acquire);
            const auto diff = static_cast<std::ptrdiff_t>(seq) - static_cast<std::ptrdiff_t>(pos + 1);
            if (diff == 0) {
                if (m_dequeue.compare_exchange_weak(pos, pos + 1, std::memory_order_relaxed)) {
                    out = c.value;
                    c.seq.store(pos + N, std::memory_order_release);
                    return true;
                }
            } else if (diff < 0) {
                return false; // empty
            } else {
                pos = m_dequeue.load(std::memory_order_relaxed);
            }
        }
    }

private:
    struct Cell {
        std::atomic<std::size_t> seq{0};
        T value{};
    };
    std::array<Cell, N> m_cells;
    alignas(64) std::atomic<std::size_t> m_enqueue{0};
    alignas(64) std::atomic<std::size_t> m_dequeue{0};
};

} // namespace sc::drivers
