// ICD-PICO v1 codec: every message and every malformed form, table-driven, plus the fixed-seed
// random and mutation campaign (also built alone under sanitizers: tests/drivers/pico.cmake).
#include "sc/drivers/pico_codec.h"

#include <QElapsedTimer>
#include <QTest>

#define PICO_CODEC_FUZZ_NO_MAIN
#include "pico_codec_fuzz_main.cpp"

using namespace sc::drivers::pico;

Q_DECLARE_METATYPE(ErrorCode)

namespace {

QByteArray lineOf(const std::string &s) { return QByteArray(s.data(), qsizetype(s.size())); }
std::string_view view(const QByteArray &b) { return std::string_view(b.constData(), std::size_t(b.size())); }

std::string formatConsole(const ConsoleLine &l)
{
    if (const auto *h = std::get_if<ConsoleHello>(&l))
        return format(*h);
    return format(std::get<Command>(l));
}

std::string formatPico(const PicoLine &l)
{
    if (const auto *h = std::get_if<PicoHello>(&l)) return format(*h);
    if (const auto *o = std::get_if<Ok>(&l)) return format(*o);
    if (const auto *e = std::get_if<Err>(&l)) return format(*e);
    return format(std::get<Stat>(l));
}

} // namespace

class TestPicoCodec : public QObject {
    Q_OBJECT
private slots:
    void consoleLine_data();
    void consoleLine();
    void picoLine_data();
    void picoLine();
    void decodedFields();
    void formatting();
    void errorCodes();
    void targets();
    void splitter();
    void splitterLimit();
    void mutationCampaign();
};

// Columns: the line, whether it parses, the refusal (code + seq), the canonical re-format.
void TestPicoCodec::consoleLine_data()
{
    QTest::addColumn<QByteArray>("line");
    QTest::addColumn<bool>("ok");
    QTest::addColumn<ErrorCode>("code");
    QTest::addColumn<uint>("seq");
    QTest::addColumn<QByteArray>("canonical");
    auto ok = [](const char *name, QByteArray line, QByteArray canon = {}) {
        QTest::newRow(name) << line << true << ErrorCode::Syntax << 0u << (canon.isEmpty() ? line + '\n' : canon);
    };
    auto bad = [](const char *name, QByteArray line, ErrorCode code, uint seq = 0) {
        QTest::newRow(name) << line << false << code << seq << QByteArray();
    };
    ok("hello", "HELLO 1 surgeon-console Abc_-09");
    ok("hello cr", "HELLO 1 c t\r", "HELLO 1 c t\n");
    ok("hello 64-char token", "HELLO 1 c " + QByteArray(64, 'z'));
    ok("enable", "ENABLE 1");
    ok("disable", "DISABLE 2");
    ok("home", "HOME 3");
    ok("stop", "STOP 4");
    ok("ping max seq", "PING 4294967295");
    ok("leading zeros", "PING 007", "PING 7\n");
    ok("set", "SET 9 -180000 90000 -90000 1000");
    ok("set zero", "SET 10 0 0 0 0");
    ok("set -0", "SET 11 -0 0 0 0", "SET 11 0 0 0 0\n");
    ok("set limits", "SET 12 180000 -90000 90000 0");
    ok("159 bytes", "SET 13 " + QByteArray(145, '0') + "1 0 0 0", "SET 13 1 0 0 0\n");

    bad("empty", "", ErrorCode::Syntax);
    bad("only cr", "\r", ErrorCode::Syntax);
    bad("160 bytes", "SET 13 " + QByteArray(146, '0') + "1 0 0 0", ErrorCode::Syntax, 13);
    bad("160 with cr", "PING 1 " + QByteArray(152, 'x') + "\r", ErrorCode::Syntax, 1);
    bad("nul", QByteArray("PING 5\0", 7), ErrorCode::Syntax, 0); // the seq field holds the NUL
    bad("tab", "PING\t5", ErrorCode::Syntax);
    bad("del", "PING 5\x7f", ErrorCode::Syntax, 0);
    bad("high byte", "PING 5 \xc3\xa9", ErrorCode::Syntax, 5);
    bad("lone cr inside", "PING\r5", ErrorCode::Syntax);
    bad("leading space", " PING 5", ErrorCode::Syntax);
    bad("trailing space", "PING 5 ", ErrorCode::Syntax, 5);
    bad("double space", "SET 5  1 2 3 4", ErrorCode::Syntax, 5);
    bad("lower case", "ping 5", ErrorCode::Unknown, 5);
    bad("unknown word", "JUMP 6", ErrorCode::Unknown, 6);
    bad("unknown no seq", "JUMP", ErrorCode::Unknown, 0);
    bad("missing seq", "ENABLE", ErrorCode::Syntax);
    bad("seq zero", "ENABLE 0", ErrorCode::Syntax);
    bad("seq overflow", "ENABLE 4294967296", ErrorCode::Syntax);
    bad("seq huge", "ENABLE 99999999999999999999999999", ErrorCode::Syntax);
    bad("seq negative", "ENABLE -1", ErrorCode::Syntax);
    bad("seq plus", "ENABLE +1", ErrorCode::Syntax);
    bad("seq hex", "ENABLE 0x1", ErrorCode::Syntax);
    bad("extra field", "STOP 7 now", ErrorCode::Syntax, 7);
    bad("set few fields", "SET 8 1 2 3", ErrorCode::Syntax, 8);
    bad("set many fields", "SET 8 1 2 3 4 5", ErrorCode::Syntax, 8);
    bad("set not a number", "SET 8 1 2 x 4", ErrorCode::Syntax, 8);
    bad("set minus only", "SET 8 - 2 3 4", ErrorCode::Syntax, 8);
    bad("set double minus", "SET 8 --1 2 3 4", ErrorCode::Syntax, 8);
    bad("set decimal point", "SET 8 1.5 2 3 4", ErrorCode::Syntax, 8);
    bad("roll high", "SET 8 180001 0 0 0", ErrorCode::Range, 8);
    bad("roll low", "SET 8 -180001 0 0 0", ErrorCode::Range, 8);
    bad("pitch high", "SET 8 0 90001 0 0", ErrorCode::Range, 8);
    bad("pitch low", "SET 8 0 -90001 0 0", ErrorCode::Range, 8);
    bad("yaw high", "SET 8 0 0 90001 0", ErrorCode::Range, 8);
    bad("yaw low", "SET 8 0 0 -90001 0", ErrorCode::Range, 8);
    bad("grip high", "SET 8 0 0 0 1001", ErrorCode::Range, 8);
    bad("grip negative", "SET 8 0 0 0 -1", ErrorCode::Range, 8);
    bad("int32 overflow", "SET 8 2147483648 0 0 0", ErrorCode::Range, 8);
    bad("huge value", "SET 8 0 0 0 999999999999999999999999999", ErrorCode::Range, 8);
    bad("hello version 2", "HELLO 2 c t", ErrorCode::Version);
    bad("hello version 0", "HELLO 0 c t", ErrorCode::Version);
    bad("hello version huge", "HELLO 99999999999999 c t", ErrorCode::Version);
    bad("hello version text", "HELLO one c t", ErrorCode::Syntax);
    bad("hello short", "HELLO 1 c", ErrorCode::Syntax);
    bad("hello long", "HELLO 1 c t x", ErrorCode::Syntax);
    bad("hello bare", "HELLO", ErrorCode::Syntax);
    bad("token 65", "HELLO 1 c " + QByteArray(65, 'z'), ErrorCode::Syntax);
    bad("token dot", "HELLO 1 c a.b", ErrorCode::Syntax);
    bad("pico hello to pico", "HELLO 1 fw 1.0 4", ErrorCode::Syntax);
    bad("answer to pico", "OK 1", ErrorCode::Unknown, 1);
}

void TestPicoCodec::consoleLine()
{
    QFETCH(QByteArray, line);
    QFETCH(bool, ok);
    QFETCH(ErrorCode, code);
    QFETCH(uint, seq);
    QFETCH(QByteArray, canonical);
    const ConsoleLine parsed = parseConsoleLine(view(line));
    if (ok) {
        QVERIFY2(!std::holds_alternative<ParseError>(parsed),
                 std::holds_alternative<ParseError>(parsed) ? std::get<ParseError>(parsed).text.c_str() : "");
        QCOMPARE(lineOf(formatConsole(parsed)), canonical);
    } else {
        QVERIFY(std::holds_alternative<ParseError>(parsed));
        const auto &e = std::get<ParseError>(parsed);
        QCOMPARE(toString(e.code), toString(code));
        QCOMPARE(e.seq, seq);
        QVERIFY(!e.text.empty());
    }
}

void TestPicoCodec::picoLine_data()
{
    QTest::addColumn<QByteArray>("line");
    QTest::addColumn<bool>("ok");
    QTest::addColumn<ErrorCode>("code");
    QTest::addColumn<QByteArray>("canonical");
    auto ok = [](const char *name, QByteArray line, QByteArray canon = {}) {
        QTest::newRow(name) << line << true << ErrorCode::Syntax << (canon.isEmpty() ? line + '\n' : canon);
    };
    auto bad = [](const char *name, QByteArray line, ErrorCode code) {
        QTest::newRow(name) << line << false << code << QByteArray();
    };
    ok("hello", "HELLO 1 pico-fw 2.1.0-rc1 4");
    ok("hello other version", "HELLO 7 fw v 3"); // the client refuses it, the codec reads it
    ok("ok", "OK 12");
    ok("ok cr", "OK 12\r", "OK 12\n");
    ok("err busy session", "ERR 0 BUSY another console is connected");
    ok("err busy no text", "ERR 5 BUSY");
    ok("err syntax", "ERR 0 SYNTAX line longer than 160 bytes");
    ok("err range", "ERR 4 RANGE value out of range");
    ok("err state", "ERR 0 STATE hello first");
    ok("err seq", "ERR 3 SEQ sequence number not increasing");
    ok("err auth", "ERR 0 AUTH bad token");
    ok("err version", "ERR 0 VERSION unsupported");
    ok("err unknown", "ERR 9 UNKNOWN unknown command");
    ok("stat", "STAT 123 0x0b -1500 2500 -3500 700 120 -80 60 500 0x0", "STAT 123 0x0b -1500 2500 -3500 700 120 -80 60 500 0x0\n");
    ok("stat upper hex", "STAT 1 0xFF 0 0 0 0 0 0 0 0 0xF", "STAT 1 0xff 0 0 0 0 0 0 0 0 0xf\n");
    ok("stat long hex", "STAT 1 0x0000000b 0 0 0 0 0 0 0 0 0x00000008", "STAT 1 0x0b 0 0 0 0 0 0 0 0 0x8\n");
    ok("stat past SET range", "STAT 1 0x00 180010 -90010 0 1003 0 0 0 0 0x0");
    ok("stat u64 time", "STAT 18446744073709551615 0x00 0 0 0 0 0 0 0 0 0x0");

    bad("empty", "", ErrorCode::Syntax);
    bad("too long", "ERR 0 SYNTAX " + QByteArray(147, 'x'), ErrorCode::Syntax);
    bad("non printable", "OK 1\x01", ErrorCode::Syntax);
    bad("ok seq 0", "OK 0", ErrorCode::Syntax);
    bad("ok no seq", "OK", ErrorCode::Syntax);
    bad("ok extra", "OK 1 2", ErrorCode::Syntax);
    bad("err unknown code", "ERR 1 OOPS text", ErrorCode::Syntax);
    bad("err lowercase code", "ERR 1 busy text", ErrorCode::Syntax);
    bad("err no code", "ERR 1", ErrorCode::Syntax);
    bad("err bad seq", "ERR x BUSY t", ErrorCode::Syntax);
    bad("err double space", "ERR 1 BUSY a  b", ErrorCode::Syntax);
    bad("hello short", "HELLO 1 fw 4", ErrorCode::Syntax);
    bad("hello axes text", "HELLO 1 fw 1.0 four", ErrorCode::Syntax);
    bad("stat few", "STAT 1 0x00 0 0 0 0 0 0 0 0", ErrorCode::Syntax);
    bad("stat many", "STAT 1 0x00 0 0 0 0 0 0 0 0 0x0 0", ErrorCode::Syntax);
    bad("stat flags decimal", "STAT 1 11 0 0 0 0 0 0 0 0 0x0", ErrorCode::Syntax);
    bad("stat flags 0x only", "STAT 1 0x 0 0 0 0 0 0 0 0 0x0", ErrorCode::Syntax);
    bad("stat flags 0X", "STAT 1 0X1 0 0 0 0 0 0 0 0 0x0", ErrorCode::Syntax);
    bad("stat flags bad digit", "STAT 1 0xg 0 0 0 0 0 0 0 0 0x0", ErrorCode::Syntax);
    bad("stat flags 9 bits", "STAT 1 0x100 0 0 0 0 0 0 0 0 0x0", ErrorCode::Range);
    bad("stat faults 5 bits", "STAT 1 0x00 0 0 0 0 0 0 0 0 0x10", ErrorCode::Range);
    bad("stat hex overflow", "STAT 1 0x1ffffffff 0 0 0 0 0 0 0 0 0x0", ErrorCode::Range);
    bad("stat time negative", "STAT -1 0x00 0 0 0 0 0 0 0 0 0x0", ErrorCode::Syntax);
    bad("stat time overflow", "STAT 18446744073709551616 0x00 0 0 0 0 0 0 0 0 0x0", ErrorCode::Range);
    bad("stat value overflow", "STAT 1 0x00 0 0 0 0 2147483648 0 0 0 0x0", ErrorCode::Range);
    bad("stat value text", "STAT 1 0x00 0 0 a 0 0 0 0 0 0x0", ErrorCode::Syntax);
    bad("unknown", "HI 1", ErrorCode::Unknown);
    bad("command to console", "PING 1", ErrorCode::Unknown);
}

void TestPicoCodec::picoLine()
{
    QFETCH(QByteArray, line);
    QFETCH(bool, ok);
    QFETCH(ErrorCode, code);
    QFETCH(QByteArray, canonical);
    const PicoLine parsed = parsePicoLine(view(line));
    if (ok) {
        QVERIFY2(!std::holds_alternative<ParseError>(parsed),
                 std::holds_alternative<ParseError>(parsed) ? std::get<ParseError>(parsed).text.c_str() : "");
        QCOMPARE(lineOf(formatPico(parsed)), canonical);
    } else {
        QVERIFY(std::holds_alternative<ParseError>(parsed));
        QCOMPARE(toString(std::get<ParseError>(parsed).code), toString(code));
    }
}

void TestPicoCodec::decodedFields()
{
    const auto set = parseConsoleLine("SET 42 -123456 7890 -90000 333");
    QVERIFY(std::holds_alternative<Command>(set));
    const Command &c = std::get<Command>(set);
    QCOMPARE(int(c.type), int(CommandType::Set));
    QCOMPARE(c.seq, 42u);
    QCOMPARE(c.target, (Counts{-123456, 7890, -90000, 333}));

    const auto hello = parseConsoleLine("HELLO 1 console-A secret_1");
    QCOMPARE(std::get<ConsoleHello>(hello), (ConsoleHello{1, "console-A", "secret_1"}));

    const auto stat = parsePicoLine("STAT 98765 0xa7 -1 2 -3 4 5 -6 7 8 0x9");
    QVERIFY(std::holds_alternative<Stat>(stat));
    const Stat &s = std::get<Stat>(stat);
    QCOMPARE(s.tMs, std::uint64_t(98765));
    QCOMPARE(s.flags, std::uint8_t(kFlagEnabled | kFlagHomed | kFlagMoving | kFlagOvercurrent | kFlagGripForceLimited));
    QCOMPARE(s.position, (Counts{-1, 2, -3, 4}));
    QCOMPARE(s.currentMa, (std::array<std::int32_t, 4>{5, -6, 7, 8}));
    QCOMPARE(s.axisFaults, std::uint8_t(0x9));

    const auto err = parsePicoLine("ERR 17 STATE not homed yet");
    QCOMPARE(std::get<Err>(err), (Err{17, ErrorCode::State, "not homed yet"}));
    const auto ph = parsePicoLine("HELLO 1 pico 0.9 4");
    QCOMPARE(std::get<PicoHello>(ph), (PicoHello{1, "pico", "0.9", 4}));
}

void TestPicoCodec::formatting()
{
    QCOMPARE(format(ConsoleHello{1, "surgeon-console", "tok"}), std::string("HELLO 1 surgeon-console tok\n"));
    QCOMPARE(format(Command{CommandType::Enable, 1, {}}), std::string("ENABLE 1\n"));
    QCOMPARE(format(Command{CommandType::Disable, 2, {}}), std::string("DISABLE 2\n"));
    QCOMPARE(format(Command{CommandType::Home, 3, {}}), std::string("HOME 3\n"));
    QCOMPARE(format(Command{CommandType::Stop, 4, {}}), std::string("STOP 4\n"));
    QCOMPARE(format(Command{CommandType::Ping, 4294967295u, {}}), std::string("PING 4294967295\n"));
    QCOMPARE(format(Command{CommandType::Set, 6, {-180000, 90000, -1, 1000}}), std::string("SET 6 -180000 90000 -1 1000\n"));
    QCOMPARE(format(PicoHello{1, "pico-sim", "1.0.0", 4}), std::string("HELLO 1 pico-sim 1.0.0 4\n"));
    QCOMPARE(format(Ok{9}), std::string("OK 9\n"));
    QCOMPARE(format(Err{0, ErrorCode::Busy, "another console is connected"}), std::string("ERR 0 BUSY another console is connected\n"));
    // Sanitising: non-printables replaced, spaces collapsed, trimmed, and truncated to the limit.
    QCOMPARE(format(Err{3, ErrorCode::Range, "  bad\tvalue  here "}), std::string("ERR 3 RANGE bad?value here\n"));
    const std::string longErr = format(Err{4294967295u, ErrorCode::Version, std::string(500, 'v')});
    QCOMPARE(longErr.size(), kMaxLineBytes);
    QVERIFY(std::holds_alternative<Err>(parsePicoLine(std::string_view(longErr).substr(0, longErr.size() - 1))));
    QCOMPARE(format(Stat{5, 0x0b, {1, -2, 3, 4}, {10, 20, 30, 40}, 0x8}), std::string("STAT 5 0x0b 1 -2 3 4 10 20 30 40 0x8\n"));
    QCOMPARE(format(Stat{}), std::string("STAT 0 0x00 0 0 0 0 0 0 0 0 0x0\n"));
}

void TestPicoCodec::errorCodes()
{
    const std::array<std::pair<ErrorCode, const char *>, 8> all{{{ErrorCode::Syntax, "SYNTAX"}, {ErrorCode::Range, "RANGE"},
        {ErrorCode::State, "STATE"}, {ErrorCode::Seq, "SEQ"}, {ErrorCode::Busy, "BUSY"}, {ErrorCode::Auth, "AUTH"},
        {ErrorCode::Version, "VERSION"}, {ErrorCode::Unknown, "UNKNOWN"}}};
    for (const auto &[code, text] : all) {
        QCOMPARE(toString(code), std::string_view(text));
        QCOMPARE(errorCodeFromString(text), std::optional<ErrorCode>(code));
        const std::string line = format(Err{77, code, "why"});
        QCOMPARE(std::get<Err>(parsePicoLine(std::string_view(line).substr(0, line.size() - 1))), (Err{77, code, "why"}));
    }
    QVERIFY(!errorCodeFromString("busy"));
    QVERIFY(!errorCodeFromString(""));
}

void TestPicoCodec::targets()
{
    QVERIFY(!checkTargets({180000, -90000, 90000, 0}));
    QVERIFY(!checkTargets({-180000, 90000, -90000, 1000}));
    QVERIFY(checkTargets({180001, 0, 0, 0}));
    QVERIFY(checkTargets({0, -90001, 0, 0}));
    QVERIFY(checkTargets({0, 0, 90001, 0}));
    QVERIFY(checkTargets({0, 0, 0, 1001}));
    QVERIFY(checkTargets({0, 0, 0, -1}));
    QCOMPARE(int(checkTargets({0, 0, 0, -1})->code), int(ErrorCode::Range));
    QVERIFY(isValidToken("A-z_09"));
    QVERIFY(isValidToken(std::string(64, 'a')));
    QVERIFY(!isValidToken(std::string(65, 'a')));
    QVERIFY(!isValidToken(""));
    QVERIFY(!isValidToken("a b"));
    QVERIFY(!isValidToken("a+b"));
}

void TestPicoCodec::splitter()
{
    LineSplitter s;
    s.feed("PI");
    QVERIFY(!s.next());
    s.feed("NG 1\r\nOK 2\nST");
    auto a = s.next();
    QVERIFY(a && !a->overlong);
    QCOMPARE(a->line, std::string("PING 1"));
    QCOMPARE(s.next()->line, std::string("OK 2"));
    QVERIFY(!s.next());
    QCOMPARE(s.pendingBytes(), std::size_t(2));
    s.feed("OP 3\n\n");
    QCOMPARE(s.next()->line, std::string("STOP 3"));
    QCOMPARE(s.next()->line, std::string()); // empty line: the parser refuses it
    QVERIFY(!s.next());
    s.feed(std::string_view("A\0B\n", 4));
    QCOMPARE(s.next()->line, std::string("A\0B", 3)); // bytes pass through; the parser judges them
    s.feed("x\r\r\n");
    QCOMPARE(s.next()->line, std::string("x\r")); // only the '\r' right before '\n' goes
    s.reset();
    QCOMPARE(s.pendingBytes(), std::size_t(0));
}

void TestPicoCodec::splitterLimit()
{
    LineSplitter s;
    // 159 bytes + '\n' = 160: accepted. 158 + "\r\n" = 160: accepted.
    s.feed(std::string(159, 'a') + "\n" + std::string(158, 'b') + "\r\n");
    QCOMPARE(s.next()->line.size(), std::size_t(159));
    QCOMPARE(s.next()->line.size(), std::size_t(158));
    // 160 bytes before the '\n': reported overlong as soon as the limit passes, before the '\n'.
    s.feed(std::string(160, 'c'));
    auto item = s.next();
    QVERIFY(item && item->overlong && item->line.empty());
    s.feed(std::string(1000, 'd')); // discarded, no second notice
    QVERIFY(!s.next());
    s.feed("tail\nOK 1\n");         // the rest up to '\n' is discarded, the next line is whole
    QCOMPARE(s.next()->line, std::string("OK 1"));
    QVERIFY(!s.next());
    // 159 + "\r\n" = 161: overlong.
    s.feed(std::string(159, 'e') + "\r\n");
    QVERIFY(s.next()->overlong);
    QVERIFY(!s.next());
}

void TestPicoCodec::mutationCampaign()
{
    QElapsedTimer timer;
    timer.start();
    std::size_t accepted = 0;
    const std::string why = picofuzz::runCampaign(20240611, 1000000, &accepted);
    QVERIFY2(why.empty(), why.c_str());
    // The campaign must exercise the accepting paths too, not only refusals.
    QVERIFY(accepted > 50000);
    qInfo("1,000,000 inputs in %lld ms, %zu accepted", static_cast<long long>(timer.elapsed()), accepted);
}

QTEST_GUILESS_MAIN(TestPicoCodec)
#include "tst_pico_codec.moc"
