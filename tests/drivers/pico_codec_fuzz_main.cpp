// Fixed-seed random and mutation test of the ICD-PICO v1 codec, standard C++ only.
//
// Three uses of this one file:
//  - built alone with -fsanitize=address,undefined (tests/drivers/pico.cmake): main() runs the
//    campaign (default 1,000,000 inputs, seed 20240611; arguments: [count] [seed]);
//  - with -DPICO_CODEC_LIBFUZZER and -fsanitize=fuzzer (clang): LLVMFuzzerTestOneInput checks one
//    input with the same properties;
//  - included by tst_pico_codec.cpp with PICO_CODEC_FUZZ_NO_MAIN defined (runs the same campaign).
//
// Properties checked for every input (an empty string means "held"):
//  1. parsing never crashes or reads out of bounds (the sanitizers watch);
//  2. a line with a byte outside printable ASCII (other than one trailing '\r'), an empty line, or
//     one longer than 160 bytes with its newline, is refused with SYNTAX in both directions;
//  3. every accepted line formats back to a valid line (≤ 160 bytes, printable, ends in '\n')
//     which parses to the same message (round trip);
//  4. every refusal carries a known code and a printable text;
//  5. the LineSplitter, fed the bytes in random chunks, yields only lines without '\n' and no
//     longer than 159 bytes.
#include "sc/drivers/pico_codec.h"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

namespace picofuzz {

namespace pc = sc::drivers::pico;

/// splitmix64: fixed, portable sequence (std distributions differ between libraries).
struct Rng {
    std::uint64_t state;
    std::uint64_t next()
    {
        std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    std::size_t below(std::size_t n) { return n == 0 ? 0 : static_cast<std::size_t>(next() % n); }
};

inline bool printable(std::string_view s)
{
    for (const char c : s) {
        const auto u = static_cast<unsigned char>(c);
        if (u < 0x20 || u > 0x7E)
            return false;
    }
    return true;
}

inline bool framingInvalid(std::string_view line)
{
    std::string_view body = line;
    if (!body.empty() && body.back() == '\r')
        body.remove_suffix(1);
    return body.empty() || line.size() + 1 > pc::kMaxLineBytes || !printable(body);
}

template <class T>
std::string roundTrip(const T &message, const char *what)
{
    const std::string out = pc::format(message);
    if (out.empty() || out.back() != '\n')
        return std::string(what) + ": formatted line does not end in a newline";
    if (out.size() > pc::kMaxLineBytes)
        return std::string(what) + ": formatted line longer than 160 bytes";
    const std::string_view body(out.data(), out.size() - 1);
    if (!printable(body))
        return std::string(what) + ": formatted line not printable";
    return std::string();
}

inline std::string checkError(const pc::ParseError &e)
{
    if (static_cast<int>(e.code) > static_cast<int>(pc::ErrorCode::Unknown))
        return "unknown error code";
    if (!printable(e.text) || e.text.empty())
        return "error text empty or not printable";
    return std::string();
}

/// Checks properties 2..4 for one line (without its '\n').
inline std::string checkLine(std::string_view line)
{
    const bool badFraming = framingInvalid(line);

    const pc::ConsoleLine c = pc::parseConsoleLine(line);
    if (const auto *e = std::get_if<pc::ParseError>(&c)) {
        if (badFraming && e->code != pc::ErrorCode::Syntax)
            return "console: badly framed line not refused with SYNTAX";
        if (auto why = checkError(*e); !why.empty())
            return "console: " + why;
    } else if (badFraming) {
        return "console: badly framed line accepted";
    } else if (const auto *h = std::get_if<pc::ConsoleHello>(&c)) {
        if (auto why = roundTrip(*h, "console HELLO"); !why.empty())
            return why;
        const std::string out = pc::format(*h);
        const pc::ConsoleLine again = pc::parseConsoleLine(std::string_view(out.data(), out.size() - 1));
        if (!std::holds_alternative<pc::ConsoleHello>(again) || std::get<pc::ConsoleHello>(again) != *h)
            return "console HELLO does not round-trip";
    } else {
        const auto &cmd = std::get<pc::Command>(c);
        if (cmd.seq == 0)
            return "command with seq 0 accepted";
        if (cmd.type == pc::CommandType::Set && pc::checkTargets(cmd.target))
            return "SET out of range accepted";
        if (auto why = roundTrip(cmd, "command"); !why.empty())
            return why;
        const std::string out = pc::format(cmd);
        const pc::ConsoleLine again = pc::parseConsoleLine(std::string_view(out.data(), out.size() - 1));
        if (!std::holds_alternative<pc::Command>(again) || std::get<pc::Command>(again) != cmd)
            return "command does not round-trip";
    }

    const pc::PicoLine p = pc::parsePicoLine(line);
    if (const auto *e = std::get_if<pc::ParseError>(&p)) {
        if (badFraming && e->code != pc::ErrorCode::Syntax)
            return "pico: badly framed line not refused with SYNTAX";
        if (auto why = checkError(*e); !why.empty())
            return "pico: " + why;
        return std::string();
    }
    if (badFraming)
        return "pico: badly framed line accepted";
    std::string out;
    if (const auto *h = std::get_if<pc::PicoHello>(&p)) {
        if (auto why = roundTrip(*h, "pico HELLO"); !why.empty())
            return why;
        out = pc::format(*h);
    } else if (const auto *ok = std::get_if<pc::Ok>(&p)) {
        if (ok->seq == 0)
            return "OK 0 accepted";
        out = pc::format(*ok);
    } else if (const auto *err = std::get_if<pc::Err>(&p)) {
        if (!printable(err->text))
            return "ERR text not printable";
        if (auto why = roundTrip(*err, "ERR"); !why.empty())
            return why;
        out = pc::format(*err);
    } else {
        const auto &st = std::get<pc::Stat>(p);
        if (st.axisFaults > pc::kAllAxisFaultBits)
            return "STAT axis_faults beyond 4 bits accepted";
        if (auto why = roundTrip(st, "STAT"); !why.empty())
            return why;
        out = pc::format(st);
    }
    if (out.size() > pc::kMaxLineBytes || out.back() != '\n')
        return "pico message formats to a bad line";
    const pc::PicoLine again = pc::parsePicoLine(std::string_view(out.data(), out.size() - 1));
    if (again.index() != p.index() || again != p)
        return "pico message does not round-trip: " + out;
    return std::string();
}

/// Property 5 on \a bytes fed in chunks chosen by \a rng.
inline std::string checkSplitter(std::string_view bytes, Rng &rng)
{
    pc::LineSplitter splitter;
    std::size_t pos = 0;
    while (pos < bytes.size()) {
        const std::size_t n = 1 + rng.below(std::min<std::size_t>(64, bytes.size() - pos));
        splitter.feed(bytes.substr(pos, n));
        pos += n;
        while (auto item = splitter.next()) {
            if (item->line.find('\n') != std::string::npos)
                return "splitter: line contains a newline";
            if (item->line.size() + 1 > pc::kMaxLineBytes)
                return "splitter: line longer than 160 bytes";
            if (item->overlong && !item->line.empty())
                return "splitter: overlong item carries bytes";
            if (!item->overlong) {
                if (auto why = checkLine(item->line); !why.empty())
                    return why;
            }
        }
        if (splitter.pendingBytes() + 1 > pc::kMaxLineBytes)
            return "splitter: holds more than one line's worth";
    }
    return std::string();
}

inline const std::vector<std::string> &seedLines()
{
    static const std::vector<std::string> lines{
        "HELLO 1 surgeon-console tok_EN-123",
        "HELLO 1 pico-fw 1.2.3 4",
        "ENABLE 1", "DISABLE 2", "HOME 3", "STOP 4", "PING 4294967295",
        "SET 5 -180000 90000 -90000 1000", "SET 6 0 0 0 0", "SET 7 180000 -90000 90000 500",
        "OK 1", "OK 4294967295",
        "ERR 0 BUSY another console is connected", "ERR 0 AUTH bad token", "ERR 0 VERSION unsupported",
        "ERR 0 STATE hello first", "ERR 9 SYNTAX malformed line", "ERR 9 RANGE value out of range",
        "ERR 9 SEQ sequence number not increasing", "ERR 9 UNKNOWN unknown command", "ERR 5 BUSY",
        "STAT 123456 0x0b -1500 2500 -3500 700 120 -80 60 500 0x0",
        "STAT 18446744073709551615 0xFF 2147483647 -2147483648 0 0 0 0 0 0 0xf",
        "STAT 0 0x00 0 0 0 0 0 0 0 0 0x8",
    };
    return lines;
}

/// One input of the campaign: a mutated valid line, or (one in eight) random bytes.
inline std::string makeInput(Rng &rng)
{
    std::string s;
    if (rng.below(8) == 0) {
        const std::size_t len = rng.below(401);
        s.resize(len);
        for (auto &c : s)
            c = static_cast<char>(rng.below(256));
        return s;
    }
    const auto &seeds = seedLines();
    s = seeds[rng.below(seeds.size())];
    const std::size_t mutations = 1 + rng.below(4);
    static const char interesting[] = {' ', '\r', '\n', '\0', '-', '0', '9', 'x', 'F', '\x7f', '\x80', '\xff', '\t'};
    for (std::size_t m = 0; m < mutations; ++m) {
        const std::size_t at = rng.below(s.size() + 1);
        switch (rng.below(9)) {
        case 0: if (at < s.size()) s[at] = static_cast<char>(s[at] ^ (1u << rng.below(8))); break;  // flip a bit
        case 1: if (at < s.size()) s[at] = static_cast<char>(rng.below(256)); break;               // any byte
        case 2: s.insert(at, 1, static_cast<char>(rng.below(256))); break;                          // insert
        case 3: if (at < s.size()) s.erase(at, 1 + rng.below(4)); break;                            // delete
        case 4: s.insert(at, 1, interesting[rng.below(sizeof interesting)]); break;
        case 5: s.insert(at, std::string(1 + rng.below(12), static_cast<char>('0' + rng.below(10)))); break; // long numbers
        case 6: if (!s.empty()) s.insert(at, s.substr(rng.below(s.size()), 1 + rng.below(40))); break;       // duplicate
        case 7: s.resize(std::min<std::size_t>(400, s.size() + rng.below(200)), 'A'); break;         // grow
        case 8: s.resize(rng.below(s.size() + 1)); break;                                           // truncate
        }
        if (s.size() > 400)
            s.resize(400);
    }
    return s;
}

/// Runs \a count inputs from \a seed. Returns the first violation ("" when all held).
inline std::string runCampaign(std::uint64_t seed, std::size_t count, std::size_t *accepted = nullptr)
{
    Rng rng{seed};
    std::size_t ok = 0;
    std::string stream;
    for (std::size_t i = 0; i < count; ++i) {
        const std::string input = makeInput(rng);
        if (auto why = checkLine(input); !why.empty())
            return "input " + std::to_string(i) + ": " + why;
        const pc::ConsoleLine c = pc::parseConsoleLine(input);
        const pc::PicoLine p = pc::parsePicoLine(input);
        if (!std::holds_alternative<pc::ParseError>(c) || !std::holds_alternative<pc::ParseError>(p))
            ++ok;
        // Every 16 inputs, the concatenation goes through the splitter as one stream.
        stream += input;
        stream += rng.below(3) == 0 ? "\r\n" : "\n";
        if (i % 16 == 15) {
            if (auto why = checkSplitter(stream, rng); !why.empty())
                return "stream ending at input " + std::to_string(i) + ": " + why;
            stream.clear();
        }
    }
    if (accepted)
        *accepted = ok;
    return std::string();
}

} // namespace picofuzz

#if defined(PICO_CODEC_LIBFUZZER)
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
    const std::string_view bytes(reinterpret_cast<const char *>(data), size);
    picofuzz::Rng rng{size};
    std::string why = picofuzz::checkLine(bytes);
    if (why.empty())
        why = picofuzz::checkSplitter(bytes, rng);
    if (!why.empty()) {
        std::fprintf(stderr, "pico codec property violated: %s\n", why.c_str());
        std::abort();
    }
    return 0;
}
#elif !defined(PICO_CODEC_FUZZ_NO_MAIN)
int main(int argc, char **argv)
{
    const std::size_t count = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 1000000;
    const std::uint64_t seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 20240611;
    std::size_t accepted = 0;
    const std::string why = picofuzz::runCampaign(seed, count, &accepted);
    if (!why.empty()) {
        std::fprintf(stderr, "FAIL (seed %llu): %s\n", static_cast<unsigned long long>(seed), why.c_str());
        return 1;
    }
    std::printf("pico codec: %zu inputs (seed %llu), %zu accepted by a parser, all properties held\n", count,
                static_cast<unsigned long long>(seed), accepted);
    return 0;
}
#endif
