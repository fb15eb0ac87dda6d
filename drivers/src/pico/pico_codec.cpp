// ICD-PICO v1 line codec: pure standard C++ (built alone for the sanitizer and libFuzzer tests).
#include "sc/drivers/pico_codec.h"

#include <charconv>
#include <limits>

namespace sc::drivers::pico {

namespace {

constexpr std::size_t kMaxFields = 12; // STAT has 12 fields, the most of any message

bool isPrintable(unsigned char c) noexcept { return c >= 0x20 && c <= 0x7E; }

/// The fields of a line split on single spaces. `count` > kMaxFields means "too many".
struct Fields {
    std::array<std::string_view, kMaxFields> field{};
    std::size_t count = 0;
};

Fields splitFields(std::string_view line) noexcept
{
    Fields f;
    std::size_t start = 0;
    while (true) {
        const std::size_t space = line.find(' ', start);
        const std::string_view piece = line.substr(start, space == std::string_view::npos ? std::string_view::npos : space - start);
        if (f.count < kMaxFields)
            f.field[f.count] = piece;
        ++f.count;
        if (space == std::string_view::npos || f.count > kMaxFields)
            break;
        start = space + 1;
    }
    return f;
}

enum class NumStatus { Ok, Malformed, Overflow };

/// Decimal integer: optional '-' (when \a allowSign), then one or more digits. Values beyond
/// [lo, hi] are Overflow (the text is still a well-formed number).
NumStatus parseDecimal(std::string_view s, bool allowSign, std::int64_t lo, std::int64_t hi, std::int64_t &out) noexcept
{
    bool negative = false;
    std::size_t i = 0;
    if (allowSign && !s.empty() && s[0] == '-') {
        negative = true;
        i = 1;
    }
    if (i >= s.size())
        return NumStatus::Malformed;
    constexpr std::int64_t kCap = std::numeric_limits<std::int64_t>::max() / 10 - 10;
    std::int64_t value = 0;
    bool overflow = false;
    for (; i < s.size(); ++i) {
        const char c = s[i];
        if (c < '0' || c > '9')
            return NumStatus::Malformed;
        if (!overflow) {
            value = value * 10 + (c - '0');
            if (value > kCap)
                overflow = true;
        }
    }
    if (negative)
        value = -value;
    if (overflow || value < lo || value > hi)
        return NumStatus::Overflow;
    out = value;
    return NumStatus::Ok;
}

/// Unsigned decimal of up to 64 bits.
NumStatus parseU64(std::string_view s, std::uint64_t &out) noexcept
{
    if (s.empty())
        return NumStatus::Malformed;
    std::uint64_t value = 0;
    bool overflow = false;
    for (const char c : s) {
        if (c < '0' || c > '9')
            return NumStatus::Malformed;
        const auto digit = static_cast<std::uint64_t>(c - '0');
        if (!overflow) {
            if (value > (std::numeric_limits<std::uint64_t>::max() - digit) / 10)
                overflow = true;
            else
                value = value * 10 + digit;
        }
    }
    if (overflow)
        return NumStatus::Overflow;
    out = value;
    return NumStatus::Ok;
}

/// "0x" followed by one or more hexadecimal digits (either case), value ≤ \a max.
NumStatus parseHex(std::string_view s, std::uint32_t max, std::uint32_t &out) noexcept
{
    if (s.size() < 3 || s[0] != '0' || s[1] != 'x')
        return NumStatus::Malformed;
    std::uint64_t value = 0;
    bool overflow = false;
    for (std::size_t i = 2; i < s.size(); ++i) {
        const char c = s[i];
        unsigned digit = 0;
        if (c >= '0' && c <= '9')
            digit = static_cast<unsigned>(c - '0');
        else if (c >= 'a' && c <= 'f')
            digit = static_cast<unsigned>(c - 'a' + 10);
        else if (c >= 'A' && c <= 'F')
            digit = static_cast<unsigned>(c - 'A' + 10);
        else
            return NumStatus::Malformed;
        if (!overflow) {
            value = value * 16 + digit;
            if (value > 0xFFFFFFFFull)
                overflow = true;
        }
    }
    if (overflow || value > max)
        return NumStatus::Overflow;
    out = static_cast<std::uint32_t>(value);
    return NumStatus::Ok;
}

bool parseSeq(std::string_view s, std::uint32_t &out) noexcept
{
    std::int64_t v = 0;
    if (parseDecimal(s, false, 1, 4294967295LL, v) != NumStatus::Ok)
        return false;
    out = static_cast<std::uint32_t>(v);
    return true;
}

std::optional<CommandType> commandFromWord(std::string_view w) noexcept
{
    if (w == "ENABLE") return CommandType::Enable;
    if (w == "DISABLE") return CommandType::Disable;
    if (w == "HOME") return CommandType::Home;
    if (w == "SET") return CommandType::Set;
    if (w == "STOP") return CommandType::Stop;
    if (w == "PING") return CommandType::Ping;
    return std::nullopt;
}

ParseError error(ErrorCode code, std::uint32_t seq, std::string_view text)
{
    return ParseError{code, seq, std::string(text)};
}

/// Best-effort seq of a line of a known word, read from its second field: for the answer
/// `ERR <seq|0> ...` even when the rest of the line is unreadable.
std::uint32_t salvageSeq(std::string_view line, bool consoleSide) noexcept
{
    const std::size_t sp = line.find(' ');
    if (sp == std::string_view::npos)
        return 0;
    const std::string_view word = line.substr(0, sp);
    const bool known = consoleSide ? commandFromWord(word).has_value() : (word == "OK" || word == "ERR");
    if (!known)
        return 0;
    std::string_view rest = line.substr(sp + 1);
    rest = rest.substr(0, rest.find(' '));
    if (rest.size() > 0 && rest.back() == '\r')
        rest.remove_suffix(1);
    std::uint32_t seq = 0;
    return parseSeq(rest, seq) ? seq : 0;
}

/// Framing checks common to both directions. On success \a body is the line without its '\r'.
std::optional<ParseError> checkFraming(std::string_view line, bool consoleSide, std::string_view &body)
{
    body = line;
    if (!body.empty() && body.back() == '\r')
        body.remove_suffix(1);
    if (line.size() + 1 > kMaxLineBytes)
        return error(ErrorCode::Syntax, salvageSeq(line, consoleSide), "line longer than 160 bytes");
    for (const char c : body) {
        if (!isPrintable(static_cast<unsigned char>(c)))
            return error(ErrorCode::Syntax, salvageSeq(line, consoleSide), "byte outside printable ASCII");
    }
    if (body.empty())
        return error(ErrorCode::Syntax, 0, "empty line");
    if (body.front() == ' ' || body.back() == ' ' || body.find("  ") != std::string_view::npos)
        return error(ErrorCode::Syntax, salvageSeq(body, consoleSide), "fields must be separated by single spaces");
    return std::nullopt;
}

void appendNumber(std::string &out, std::int64_t v)
{
    char buf[24];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
}

void appendUnsigned(std::string &out, std::uint64_t v)
{
    char buf[24];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
}

void appendHex(std::string &out, std::uint32_t v, int minDigits)
{
    char buf[12];
    const auto r = std::to_chars(buf, buf + sizeof buf, v, 16);
    out += "0x";
    for (int pad = minDigits - static_cast<int>(r.ptr - buf); pad > 0; --pad)
        out += '0';
    out.append(buf, r.ptr);
}

} // namespace

std::string_view toString(ErrorCode code) noexcept
{
    switch (code) {
    case ErrorCode::Syntax: return "SYNTAX";
    case ErrorCode::Range: return "RANGE";
    case ErrorCode::State: return "STATE";
    case ErrorCode::Seq: return "SEQ";
    case ErrorCode::Busy: return "BUSY";
    case ErrorCode::Auth: return "AUTH";
    case ErrorCode::Version: return "VERSION";
    case ErrorCode::Unknown: return "UNKNOWN";
    }
    return "UNKNOWN";
}

std::optional<ErrorCode> errorCodeFromString(std::string_view text) noexcept
{
    for (auto code : {ErrorCode::Syntax, ErrorCode::Range, ErrorCode::State, ErrorCode::Seq,
                      ErrorCode::Busy, ErrorCode::Auth, ErrorCode::Version, ErrorCode::Unknown}) {
        if (toString(code) == text)
            return code;
    }
    return std::nullopt;
}

std::string_view toString(CommandType type) noexcept
{
    switch (type) {
    case CommandType::Enable: return "ENABLE";
    case CommandType::Disable: return "DISABLE";
    case CommandType::Home: return "HOME";
    case CommandType::Set: return "SET";
    case CommandType::Stop: return "STOP";
    case CommandType::Ping: return "PING";
    }
    return "PING";
}

bool isValidToken(std::string_view token) noexcept
{
    if (token.empty() || token.size() > kMaxTokenLength)
        return false;
    for (const char c : token) {
        const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
        if (!ok)
            return false;
    }
    return true;
}

bool isValidWord(std::string_view word) noexcept
{
    if (word.empty() || word.size() >= kMaxLineBytes)
        return false;
    for (const char c : word) {
        if (c == ' ' || !isPrintable(static_cast<unsigned char>(c)))
            return false;
    }
    return true;
}

std::optional<ParseError> checkTargets(const Counts &t)
{
    if (t.rollMdeg < -kRollLimitMdeg || t.rollMdeg > kRollLimitMdeg)
        return ParseError{ErrorCode::Range, 0, "roll outside -180000..180000"};
    if (t.pitchMdeg < -kPitchLimitMdeg || t.pitchMdeg > kPitchLimitMdeg)
        return ParseError{ErrorCode::Range, 0, "pitch outside -90000..90000"};
    if (t.yawMdeg < -kYawLimitMdeg || t.yawMdeg > kYawLimitMdeg)
        return ParseError{ErrorCode::Range, 0, "yaw outside -90000..90000"};
    if (t.gripPermille < 0 || t.gripPermille > kGripMaxPermille)
        return ParseError{ErrorCode::Range, 0, "grip outside 0..1000"};
    return std::nullopt;
}

ConsoleLine parseConsoleLine(std::string_view line)
{
    std::string_view body;
    if (auto e = checkFraming(line, true, body))
        return *e;
    const Fields f = splitFields(body);
    const std::string_view word = f.field[0];

    if (word == "HELLO") {
        std::int64_t version = 0;
        if (f.count < 2)
            return error(ErrorCode::Syntax, 0, "HELLO needs: HELLO 1 <client-name> <token>");
        const NumStatus vs = parseDecimal(f.field[1], false, 0, 4294967295LL, version);
        if (vs == NumStatus::Malformed)
            return error(ErrorCode::Syntax, 0, "HELLO version is not a decimal number");
        if (vs == NumStatus::Overflow || version != kProtocolVersion)
            return error(ErrorCode::Version, 0, "unsupported");
        if (f.count != 4)
            return error(ErrorCode::Syntax, 0, "HELLO needs: HELLO 1 <client-name> <token>");
        if (!isValidWord(f.field[2]))
            return error(ErrorCode::Syntax, 0, "bad client name");
        if (!isValidToken(f.field[3]))
            return error(ErrorCode::Syntax, 0, "token must be 1..64 of [A-Za-z0-9_-]");
        return ConsoleHello{kProtocolVersion, std::string(f.field[2]), std::string(f.field[3])};
    }

    const auto type = commandFromWord(word);
    if (!type) {
        std::uint32_t seq = 0;
        if (f.count >= 2 && f.count <= kMaxFields && !parseSeq(f.field[1], seq))
            seq = 0;
        return error(ErrorCode::Unknown, seq, "unknown command");
    }
    std::uint32_t seq = 0;
    if (f.count < 2 || !parseSeq(f.field[1], seq))
        return error(ErrorCode::Syntax, 0, "missing or bad sequence number (1..4294967295)");

    Command cmd{*type, seq, {}};
    if (*type != CommandType::Set) {
        if (f.count != 2)
            return error(ErrorCode::Syntax, seq, "unexpected field after sequence number");
        return cmd;
    }
    if (f.count != 6)
        return error(ErrorCode::Syntax, seq, "SET needs: SET <seq> <roll> <pitch> <yaw> <grip>");
    std::array<std::int64_t, 4> v{};
    bool overflow = false;
    for (std::size_t i = 0; i < 4; ++i) {
        const NumStatus s = parseDecimal(f.field[2 + i], true, std::numeric_limits<std::int32_t>::min(),
                                         std::numeric_limits<std::int32_t>::max(), v[i]);
        if (s == NumStatus::Malformed)
            return error(ErrorCode::Syntax, seq, "SET value is not a decimal integer");
        overflow = overflow || s == NumStatus::Overflow;
    }
    if (overflow)
        return error(ErrorCode::Range, seq, "value out of range");
    cmd.target = Counts{static_cast<std::int32_t>(v[0]), static_cast<std::int32_t>(v[1]),
                        static_cast<std::int32_t>(v[2]), static_cast<std::int32_t>(v[3])};
    if (auto e = checkTargets(cmd.target)) {
        e->seq = seq;
        return *e;
    }
    return cmd;
}

PicoLine parsePicoLine(std::string_view line)
{
    std::string_view body;
    if (auto e = checkFraming(line, false, body))
        return *e;
    const Fields f = splitFields(body);
    const std::string_view word = f.field[0];

    if (word == "OK") {
        std::uint32_t seq = 0;
        if (f.count != 2 || !parseSeq(f.field[1], seq))
            return error(ErrorCode::Syntax, 0, "OK needs: OK <seq>");
        return Ok{seq};
    }
    if (word == "ERR") {
        if (f.count < 3)
            return error(ErrorCode::Syntax, 0, "ERR needs: ERR <seq> <CODE> <text>");
        std::uint32_t seq = 0;
        if (f.field[1] != "0" && !parseSeq(f.field[1], seq))
            return error(ErrorCode::Syntax, 0, "ERR with a bad sequence number");
        const auto code = errorCodeFromString(f.field[2]);
        if (!code)
            return error(ErrorCode::Syntax, seq, "ERR with an unknown code");
        // The text is the rest of the line after the code (it may hold spaces).
        const std::size_t textStart = static_cast<std::size_t>(f.field[2].data() - body.data()) + f.field[2].size();
        std::string text = textStart < body.size() ? std::string(body.substr(textStart + 1)) : std::string();
        return Err{seq, *code, std::move(text)};
    }
    if (word == "HELLO") {
        if (f.count != 5)
            return error(ErrorCode::Syntax, 0, "HELLO needs: HELLO 1 <firmware-name> <firmware-version> <axes>");
        std::int64_t version = 0;
        std::int64_t axes = 0;
        const NumStatus vs = parseDecimal(f.field[1], false, 0, 4294967295LL, version);
        const NumStatus as = parseDecimal(f.field[4], false, 0, 4294967295LL, axes);
        if (vs == NumStatus::Malformed || as == NumStatus::Malformed)
            return error(ErrorCode::Syntax, 0, "HELLO version and axes must be decimal numbers");
        if (vs == NumStatus::Overflow || as == NumStatus::Overflow)
            return error(ErrorCode::Range, 0, "HELLO version or axes out of range");
        return PicoHello{static_cast<std::uint32_t>(version), std::string(f.field[2]), std::string(f.field[3]),
                         static_cast<std::uint32_t>(axes)};
    }
    if (word == "STAT") {
        if (f.count != 12)
            return error(ErrorCode::Syntax, 0, "STAT needs 11 fields");
        Stat s;
        switch (parseU64(f.field[1], s.tMs)) {
        case NumStatus::Ok: break;
        case NumStatus::Malformed: return error(ErrorCode::Syntax, 0, "STAT t_ms is not a decimal number");
        case NumStatus::Overflow: return error(ErrorCode::Range, 0, "STAT t_ms out of range");
        }
        std::uint32_t flags = 0;
        std::uint32_t faults = 0;
        const NumStatus fs = parseHex(f.field[2], 0xFF, flags);
        const NumStatus xs = parseHex(f.field[11], kAllAxisFaultBits, faults);
        if (fs == NumStatus::Malformed || xs == NumStatus::Malformed)
            return error(ErrorCode::Syntax, 0, "STAT flags and axis_faults must be 0x-prefixed hexadecimal");
        std::array<std::int64_t, 8> v{};
        bool overflow = fs == NumStatus::Overflow || xs == NumStatus::Overflow;
        for (std::size_t i = 0; i < 8; ++i) {
            const NumStatus st = parseDecimal(f.field[3 + i], true, std::numeric_limits<std::int32_t>::min(),
                                              std::numeric_limits<std::int32_t>::max(), v[i]);
            if (st == NumStatus::Malformed)
                return error(ErrorCode::Syntax, 0, "STAT value is not a decimal integer");
            overflow = overflow || st == NumStatus::Overflow;
        }
        if (overflow)
            return error(ErrorCode::Range, 0, "STAT value out of range");
        s.flags = static_cast<std::uint8_t>(flags);
        s.axisFaults = static_cast<std::uint8_t>(faults);
        s.position = Counts{static_cast<std::int32_t>(v[0]), static_cast<std::int32_t>(v[1]),
                            static_cast<std::int32_t>(v[2]), static_cast<std::int32_t>(v[3])};
        for (std::size_t i = 0; i < 4; ++i)
            s.currentMa[i] = static_cast<std::int32_t>(v[4 + i]);
        return s;
    }
    return error(ErrorCode::Unknown, 0, "unknown message");
}

std::string format(const ConsoleHello &hello)
{
    std::string out = "HELLO ";
    appendUnsigned(out, hello.version);
    out += ' ';
    out += hello.clientName;
    out += ' ';
    out += hello.token;
    out += '\n';
    return out;
}

std::string format(const Command &command)
{
    std::string out(toString(command.type));
    out += ' ';
    appendUnsigned(out, command.seq);
    if (command.type == CommandType::Set) {
        for (const std::int32_t v : {command.target.rollMdeg, command.target.pitchMdeg, command.target.yawMdeg,
                                     command.target.gripPermille}) {
            out += ' ';
            appendNumber(out, v);
        }
    }
    out += '\n';
    return out;
}

std::string format(const PicoHello &hello)
{
    std::string out = "HELLO ";
    appendUnsigned(out, hello.version);
    out += ' ';
    out += hello.firmwareName;
    out += ' ';
    out += hello.firmwareVersion;
    out += ' ';
    appendUnsigned(out, hello.axes);
    out += '\n';
    return out;
}

std::string format(const Ok &ok)
{
    std::string out = "OK ";
    appendUnsigned(out, ok.seq);
    out += '\n';
    return out;
}

std::string format(const Err &err)
{
    std::string out = "ERR ";
    appendUnsigned(out, err.seq);
    out += ' ';
    out += toString(err.code);
    // Sanitised text: printable, single spaces, no leading/trailing space, line ≤ kMaxLineBytes.
    std::string text;
    for (const char c : err.text) {
        const char s = isPrintable(static_cast<unsigned char>(c)) ? c : '?';
        if (s == ' ' && (text.empty() || text.back() == ' '))
            continue;
        text += s;
    }
    const std::size_t room = kMaxLineBytes - 1 - out.size() - 1; // newline, separating space
    if (text.size() > room)
        text.resize(room);
    while (!text.empty() && text.back() == ' ')
        text.pop_back();
    if (!text.empty()) {
        out += ' ';
        out += text;
    }
    out += '\n';
    return out;
}

std::string format(const Stat &stat)
{
    std::string out = "STAT ";
    appendUnsigned(out, stat.tMs);
    out += ' ';
    appendHex(out, stat.flags, 2);
    for (const std::int32_t v : {stat.position.rollMdeg, stat.position.pitchMdeg, stat.position.yawMdeg,
                                 stat.position.gripPermille, stat.currentMa[0], stat.currentMa[1],
                                 stat.currentMa[2], stat.currentMa[3]}) {
        out += ' ';
        appendNumber(out, v);
    }
    out += ' ';
    appendHex(out, stat.axisFaults, 1);
    out += '\n';
    return out;
}

void LineSplitter::feed(std::string_view bytes)
{
    for (const char c : bytes) {
        if (m_discarding) {
            if (c == '\n')
                m_discarding = false;
            continue;
        }
        if (c == '\n') {
            if (!m_current.empty() && m_current.back() == '\r')
                m_current.pop_back();
            m_ready.push_back(Item{std::move(m_current), false});
            m_current.clear();
            continue;
        }
        m_current += c;
        // Room for the '\n' still to come: more than m_max - 1 bytes can never make a valid line.
        if (m_current.size() + 1 > m_max) {
            m_current.clear();
            m_discarding = true;
            m_ready.push_back(Item{std::string(), true});
        }
    }
}

std::optional<LineSplitter::Item> LineSplitter::next()
{
    if (m_ready.empty())
        return std::nullopt;
    Item item = std::move(m_ready.front());
    m_ready.pop_front();
    return item;
}

void LineSplitter::reset()
{
    m_current.clear();
    m_discarding = false;
    m_ready.clear();
}

} // namespace sc::drivers::pico
