#pragma once
/// \file pico_codec.h
/// Line codec of ICD-PICO v1 (/work/shared/icd/pico-tcp.md, docs/pico-link.md): parses and
/// formats every message exchanged between the console (TCP client) and the instrument
/// controller (Raspberry Pi Pico, TCP server), and splits a byte stream into lines.
///
/// Pure standard C++ (no Qt, no I/O, no clocks) so that it can be built alone with sanitizers and
/// libFuzzer. Parsing never throws, never allocates beyond the size of its input, and never reads
/// outside the given std::string_view, whatever the bytes.

#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <string_view>
#include <variant>

namespace sc::drivers::pico {

inline constexpr std::uint32_t kProtocolVersion = 1;
inline constexpr std::uint32_t kAxisCount = 4;
/// Longest line allowed, in bytes, including the terminating '\n' (and a '\r' before it).
inline constexpr std::size_t kMaxLineBytes = 160;
/// Longest token (shared secret), in characters of [A-Za-z0-9_-].
inline constexpr std::size_t kMaxTokenLength = 64;

inline constexpr std::int32_t kRollLimitMdeg = 180000;   ///< |roll| ≤ this [mdeg]
inline constexpr std::int32_t kPitchLimitMdeg = 90000;   ///< |pitch| ≤ this [mdeg]
inline constexpr std::int32_t kYawLimitMdeg = 90000;     ///< |yaw| ≤ this [mdeg]
inline constexpr std::int32_t kGripMaxPermille = 1000;   ///< grip in 0..this [permille]

/// Telemetry flag bits (STAT <flags>).
enum StatFlag : std::uint8_t {
    kFlagEnabled = 1u << 0,
    kFlagHomed = 1u << 1,
    kFlagMoving = 1u << 2,
    kFlagFault = 1u << 3,
    kFlagWatchdog = 1u << 4,
    kFlagOvercurrent = 1u << 5,
    kFlagHoming = 1u << 6,
    kFlagGripForceLimited = 1u << 7,
};

/// Axis bits (STAT <axis_faults>), and the index of each axis in the 4-element arrays below.
enum Axis : std::uint8_t { kAxisRoll = 0, kAxisPitch = 1, kAxisYaw = 2, kAxisGrip = 3 };
inline constexpr std::uint8_t kAllAxisFaultBits = 0x0F;

/// The error codes of ICD-PICO v1, in the order of the ICD.
enum class ErrorCode : std::uint8_t { Syntax, Range, State, Seq, Busy, Auth, Version, Unknown };

/// "SYNTAX", "RANGE", … as on the wire.
std::string_view toString(ErrorCode code) noexcept;
/// Inverse of toString(); nothing for any other text (case-sensitive).
std::optional<ErrorCode> errorCodeFromString(std::string_view text) noexcept;

/// Commands with a sequence number (console → Pico).
enum class CommandType : std::uint8_t { Enable, Disable, Home, Set, Stop, Ping };
/// "ENABLE", "DISABLE", … as on the wire.
std::string_view toString(CommandType type) noexcept;

/// Targets or positions in wire units.
struct Counts {
    std::int32_t rollMdeg = 0;     ///< [mdeg]
    std::int32_t pitchMdeg = 0;    ///< [mdeg]
    std::int32_t yawMdeg = 0;      ///< [mdeg]
    std::int32_t gripPermille = 0; ///< [permille] 0 open … 1000 closed
    friend bool operator==(const Counts &, const Counts &) = default;
};

/// `HELLO 1 <client-name> <token>` (console → Pico).
struct ConsoleHello {
    std::uint32_t version = kProtocolVersion;
    std::string clientName; ///< 1.. printable non-space characters
    std::string token;      ///< 1..64 of [A-Za-z0-9_-]
    friend bool operator==(const ConsoleHello &, const ConsoleHello &) = default;
};

/// `ENABLE|DISABLE|HOME|STOP|PING <seq>` or `SET <seq> <roll> <pitch> <yaw> <grip>`.
struct Command {
    CommandType type = CommandType::Ping;
    std::uint32_t seq = 1;  ///< 1..4294967295
    Counts target;          ///< SET only (zero otherwise)
    friend bool operator==(const Command &, const Command &) = default;
};

/// `HELLO 1 <firmware-name> <firmware-version> <axes>` (Pico → console).
struct PicoHello {
    std::uint32_t version = kProtocolVersion;
    std::string firmwareName;    ///< 1.. printable non-space characters
    std::string firmwareVersion; ///< 1.. printable non-space characters
    std::uint32_t axes = kAxisCount;
    friend bool operator==(const PicoHello &, const PicoHello &) = default;
};

/// `OK <seq>`.
struct Ok {
    std::uint32_t seq = 0;
    friend bool operator==(const Ok &, const Ok &) = default;
};

/// `ERR <seq|0> <CODE> <text>`. The text may be empty when parsing (the ICD writes `ERR <seq>
/// BUSY`); formatting always writes one.
struct Err {
    std::uint32_t seq = 0; ///< 0: not tied to a command (HELLO, BUSY session, unreadable line)
    ErrorCode code = ErrorCode::Syntax;
    std::string text;      ///< printable ASCII, single spaces
    friend bool operator==(const Err &, const Err &) = default;
};

/// `STAT <t_ms> <flags> <roll> <pitch> <yaw> <grip> <i_roll> <i_pitch> <i_yaw> <i_grip> <axis_faults>`.
/// Positions and currents are any 32-bit signed value (a real encoder may read slightly past the
/// SET ranges); flags must fit 8 bits and axis_faults 4 bits (RANGE otherwise).
struct Stat {
    std::uint64_t tMs = 0;        ///< [ms] since the Pico started
    std::uint8_t flags = 0;       ///< StatFlag bits
    Counts position;              ///< [mdeg, permille]
    std::array<std::int32_t, 4> currentMa{}; ///< [mA] roll, pitch, yaw, grip
    std::uint8_t axisFaults = 0;  ///< Axis bits
    friend bool operator==(const Stat &, const Stat &) = default;
};

/// Why a line was refused, with the sequence number to answer with (`ERR <seq|0> <code> <text>`):
/// the line's own seq when it could be read (the command word is known and its seq field is a
/// valid seq), 0 otherwise.
struct ParseError {
    ErrorCode code = ErrorCode::Syntax;
    std::uint32_t seq = 0;
    std::string text;  ///< short explanation, printable ASCII
    friend bool operator==(const ParseError &, const ParseError &) = default;
};

/// What the Pico may receive.
using ConsoleLine = std::variant<ConsoleHello, Command, ParseError>;
/// What the console may receive.
using PicoLine = std::variant<PicoHello, Ok, Err, Stat, ParseError>;

/// Parses one line received by the Pico. \a line is the line without its '\n'; one trailing '\r'
/// is ignored. Error codes: SYNTAX (too long, non-printable byte, bad spacing, bad number or seq,
/// wrong field count, bad token or name), RANGE (SET value outside the ICD ranges), VERSION
/// (a well-formed HELLO of another protocol version), UNKNOWN (unknown command word).
ConsoleLine parseConsoleLine(std::string_view line);

/// Parses one line received by the console (same framing rules). Error codes: SYNTAX, RANGE
/// (STAT flags > 0xFF or axis_faults > 0xF), UNKNOWN (unknown message word).
PicoLine parsePicoLine(std::string_view line);

/// Checks SET targets against the ICD ranges (roll ±180000, pitch/yaw ±90000 mdeg, grip
/// 0..1000 ‰). Returns the RANGE error naming the first offending value, or nothing.
std::optional<ParseError> checkTargets(const Counts &target);

/// True when \a token is 1..64 characters of [A-Za-z0-9_-].
bool isValidToken(std::string_view token) noexcept;
/// True when \a word is 1.. printable ASCII characters without a space (names, versions).
bool isValidWord(std::string_view word) noexcept;

/// Formatting: each returns the complete line including '\n'. Words that would break the
/// grammar (names, tokens) are written as given: validate them first (isValidToken/isValidWord);
/// an Err text is sanitised (non-printable bytes → '?', runs of spaces → one) and truncated so
/// the line never exceeds kMaxLineBytes.
std::string format(const ConsoleHello &hello);
std::string format(const Command &command);
std::string format(const PicoHello &hello);
std::string format(const Ok &ok);
std::string format(const Err &err);
std::string format(const Stat &stat);

/// Accumulates received bytes and yields complete lines, without '\n' and without a '\r' right
/// before it. A line longer than \a maxLineBytes (including its terminator) is reported once as
/// overlong as soon as the limit is passed, and its bytes are discarded up to the next '\n'.
class LineSplitter {
public:
    struct Item {
        std::string line;      ///< empty when overlong
        bool overlong = false; ///< the line passed the limit and was discarded
    };

    explicit LineSplitter(std::size_t maxLineBytes = kMaxLineBytes) : m_max(maxLineBytes) {}

    /// Appends received bytes (any values).
    void feed(std::string_view bytes);
    /// Next complete line or overlong notice, in order of arrival; nothing when none is ready.
    std::optional<Item> next();
    /// Forgets everything (new connection).
    void reset();
    /// Bytes of the incomplete line held so far.
    std::size_t pendingBytes() const noexcept { return m_current.size(); }

private:
    std::size_t m_max;
    std::string m_current;
    bool m_discarding = false;
    std::deque<Item> m_ready;
};

} // namespace sc::drivers::pico
