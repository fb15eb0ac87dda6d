#include "hazard_log.h"

#include <QDir>
#include <QDirIterator>
#include <QFile>
#include <QFileInfo>
#include <QRegularExpression>

namespace sc::safety {

namespace {

enum Column { ColId, ColHazard, ColCause, ColEffect, ColSeverity, ColProbability, ColMitigation, ColVerifiedBy, ColResidual, ColumnCount };

/// A note shorter than this is not an explanation of why a risk stays unacceptable.
constexpr qsizetype kMinimumNote = 20;

QString readText(const QString &path, bool *ok)
{
    QFile f(path);
    *ok = f.open(QIODevice::ReadOnly);
    return *ok ? QString::fromUtf8(f.readAll()) : QString();
}

/// "| a | b\|c |" → {"a", "b|c"}: cells of one markdown table line, trimmed.
QStringList splitRow(const QString &line)
{
    QString s = line.trimmed();
    if (s.startsWith(QLatin1Char('|')))
        s.remove(0, 1);
    if (s.endsWith(QLatin1Char('|')) && !s.endsWith(QLatin1String("\\|")))
        s.chop(1);
    QStringList cells;
    QString cell;
    for (qsizetype i = 0; i < s.size(); ++i) {
        if (s[i] == QLatin1Char('\\') && i + 1 < s.size() && s[i + 1] == QLatin1Char('|')) {
            cell += QLatin1Char('|');
            ++i;
        } else if (s[i] == QLatin1Char('|')) {
            cells << cell.trimmed();
            cell.clear();
        } else {
            cell += s[i];
        }
    }
    cells << cell.trimmed();
    return cells;
}

bool isSeparatorRow(const QStringList &cells)
{
    static const QRegularExpression dashes(QStringLiteral("^:?-{3,}:?$"));
    for (const QString &c : cells)
        if (!dashes.match(c).hasMatch())
            return false;
    return !cells.isEmpty();
}

struct Row {
    int line = 0; ///< 1-based line in the markdown
    QStringList cells;
};

struct Table {
    bool found = false;
    int headerLine = 0;
    QList<Row> rows;
    QList<Problem> problems;
};

QString lineRef(int line)
{
    return QStringLiteral("line %1").arg(line);
}

/// The hazard table: the one table whose header is hazardColumns(), with its rows.
Table parseTable(const QString &markdown)
{
    Table t;
    const QStringList lines = markdown.split(QLatin1Char('\n'));
    const QStringList columns = hazardColumns();
    for (qsizetype i = 0; i < lines.size(); ++i) {
        const QString line = lines[i].trimmed();
        if (!line.startsWith(QLatin1Char('|')))
            continue;
        const QStringList cells = splitRow(line);
        const bool header = i + 1 < lines.size() && isSeparatorRow(splitRow(lines[i + 1]));
        if (!header || cells.value(0).compare(QLatin1String("id"), Qt::CaseInsensitive) != 0)
            continue;
        const int lineNo = static_cast<int>(i) + 1;
        if (cells != columns) {
            t.problems << Problem{lineRef(lineNo), QString(),
                                  QStringLiteral("a table with an id column whose columns are not exactly | %1 |")
                                      .arg(columns.join(QStringLiteral(" | ")))};
            continue;
        }
        if (t.found) {
            t.problems << Problem{lineRef(lineNo), QString(),
                                  QStringLiteral("a second hazard table (the first is on line %1): the log is one table").arg(t.headerLine)};
            continue;
        }
        t.found = true;
        t.headerLine = lineNo;
        for (qsizetype j = i + 2; j < lines.size() && lines[j].trimmed().startsWith(QLatin1Char('|')); ++j)
            t.rows << Row{static_cast<int>(j) + 1, splitRow(lines[j])};
    }
    return t;
}

std::optional<int> scale(const QString &cell)
{
    static const QRegularExpression digit(QStringLiteral("^[1-5]$"));
    if (!digit.match(cell).hasMatch())
        return std::nullopt;
    return cell.toInt();
}

QStringList backticked(const QString &cell)
{
    static const QRegularExpression span(QStringLiteral("`([^`]+)`"));
    QStringList out;
    for (auto it = span.globalMatch(cell); it.hasNext();)
        out << it.next().captured(1).trimmed();
    return out;
}

/// `Class::function` is in \a text: literally, or as a function of a class, struct or namespace
/// of that name defined there (methods defined inside their class, free functions in a namespace).
bool symbolIn(const QString &symbol, const QString &text)
{
    if (text.contains(symbol))
        return true;
    const qsizetype cut = symbol.lastIndexOf(QLatin1String("::"));
    const QString function = symbol.mid(cut + 2);
    QString owner = symbol.left(cut);
    owner = owner.mid(owner.lastIndexOf(QLatin1String("::")) + (owner.contains(QLatin1String("::")) ? 2 : 0));
    const QRegularExpression scope(QStringLiteral("\\b(class|struct|namespace)\\s+([A-Za-z_][A-Za-z0-9_:]*::)?%1\\b")
                                       .arg(QRegularExpression::escape(owner)));
    const QRegularExpression call(QStringLiteral("\\b%1\\s*\\(").arg(QRegularExpression::escape(function)));
    return scope.match(text).hasMatch() && call.match(text).hasMatch();
}

void checkMitigation(const QString &where, const QString &cell, const Evidence &ev, QList<Problem> &out)
{
    static const QRegularExpression pathRe(QStringLiteral("^[A-Za-z0-9_.-]+(/[A-Za-z0-9_.-]+)+\\.(cpp|h)$"));
    static const QRegularExpression symbolRe(QStringLiteral("^([A-Za-z_][A-Za-z0-9_]*::)+~?[A-Za-z_][A-Za-z0-9_]*$"));
    QStringList files, symbols;
    for (const QString &s : backticked(cell)) {
        if (pathRe.match(s).hasMatch())
            files << s;
        else if (symbolRe.match(s).hasMatch())
            symbols << s;
    }
    if (files.isEmpty()) {
        out << Problem{where, QString(), QStringLiteral("the mitigation names no file of the code (`dir/file.cpp`)")};
        return;
    }
    QStringList present;
    for (const QString &f : files) {
        if (ev.codeFiles.contains(f))
            present << f;
        else
            out << Problem{where, f, QStringLiteral("no such file in core/, drivers/, ui/ or app/")};
    }
    for (const QString &s : symbols) {
        bool found = false;
        for (const QString &f : present)
            found = found || symbolIn(s, ev.codeFiles.value(f));
        if (!found && !present.isEmpty())
            out << Problem{where, s, QStringLiteral("not found in %1").arg(present.join(QStringLiteral(", ")))};
    }
}

bool isSpecialFunction(const QString &f)
{
    return f == QLatin1String("initTestCase") || f == QLatin1String("cleanupTestCase") || f == QLatin1String("init")
        || f == QLatin1String("cleanup");
}

void checkReferences(const QString &where, const QString &cell, const Evidence &ev, QList<Problem> &out)
{
    const QList<Reference> refs = parseReferences(cell);
    if (refs.isEmpty()) {
        out << Problem{where, QString(), QStringLiteral("no \"verified by\": name at least one test (tst_name::function) or scenario:FILE")};
        return;
    }
    for (const Reference &r : refs) {
        switch (r.kind) {
        case Reference::Kind::Invalid:
            out << Problem{where, r.text, QStringLiteral("not a reference: write tst_name::function or scenario:FILE")};
            break;
        case Reference::Kind::Test: {
            const auto suite = ev.testFunctions.constFind(r.suite);
            if (suite == ev.testFunctions.constEnd()) {
                out << Problem{where, r.text, QStringLiteral("no tests/**/%1.cpp").arg(r.suite)};
                break;
            }
            if (r.function.endsWith(QLatin1String("_data")))
                out << Problem{where, r.text, QStringLiteral("%1 is a _data function, not a test").arg(r.function)};
            else if (isSpecialFunction(r.function))
                out << Problem{where, r.text, QStringLiteral("%1 prepares or cleans up, it is not a test").arg(r.function)};
            else if (!suite->contains(r.function))
                out << Problem{where, r.text,
                               QStringLiteral("no test function %1 in the private slots of tests/**/%2.cpp").arg(r.function, r.suite)};
            if (!ev.registeredTests.contains(r.suite))
                out << Problem{where, r.text,
                               QStringLiteral("%1 is not registered with CTest (no add_test in the build directory's CTestTestfile.cmake)")
                                   .arg(r.suite)};
            break;
        }
        case Reference::Kind::Scenario: {
            if (!ev.scenarios.contains(r.scenario)) {
                out << Problem{where, r.text, QStringLiteral("no resources/scenarios/%1").arg(r.scenario)};
                break;
            }
            bool run = false;
            for (auto it = ev.testSources.constBegin(); it != ev.testSources.constEnd() && !run; ++it)
                run = ev.registeredTests.contains(it.key()) && it.value().contains(r.scenario);
            if (!run)
                out << Problem{where, r.text, QStringLiteral("run by no registered test (no tests/**/tst_*.cpp that CTest runs names it)")};
            break;
        }
        }
    }
}

void checkResidual(const QString &where, const QString &cell, std::optional<int> severity, std::optional<int> probability,
                   QList<Problem> &out)
{
    const auto say = [&](const QString &message) { out << Problem{where, QString(), message}; };
    const std::optional<Residual> r = parseResidual(cell);
    if (!r) {
        say(QStringLiteral("residual must read CLASS (P before→after, R before→after): note — got \"%1\"").arg(cell.left(60)));
        return;
    }
    if (r->probabilityAfter < 1 || r->probabilityAfter > 5) {
        say(QStringLiteral("residual probability %1 is not 1..5").arg(r->probabilityAfter));
        return;
    }
    if (!severity || !probability)
        return; // reported with the column
    const int s = *severity, before = *probability, after = r->probabilityAfter;
    if (r->probabilityBefore != before)
        say(QStringLiteral("residual: P before is %1, the probability column says %2").arg(r->probabilityBefore).arg(before));
    if (after > before)
        say(QStringLiteral("residual: P %1 after is above P %2 before (a mitigation cannot raise it)").arg(after).arg(before));
    if (r->riskBefore != s * before)
        say(QStringLiteral("residual: R before is %1, S × P = %2 × %3 = %4").arg(r->riskBefore).arg(s).arg(before).arg(s * before));
    if (r->riskAfter != s * after)
        say(QStringLiteral("residual: R after is %1, S × P = %2 × %3 = %4").arg(r->riskAfter).arg(s).arg(after).arg(s * after));
    const RiskClass expected = riskClass(s, after);
    if (r->riskClass != expected)
        say(QStringLiteral("residual: class %1, but S × P = %2 is %3").arg(describe(r->riskClass)).arg(s * after).arg(describe(expected)));
    else if (expected == RiskClass::Unacceptable && r->note.trimmed().size() < kMinimumNote)
        say(QStringLiteral("unacceptable after mitigation without a note saying why"));
}

// --- C++ source: comments and literals out, then tokens ----------------------------------------

bool isIdentChar(QChar c)
{
    return c.isLetterOrNumber() || c == QLatin1Char('_');
}

/// \a s without comments, string and character literals (raw strings included); newlines kept.
QString stripCpp(const QString &s)
{
    QString out;
    out.reserve(s.size());
    const qsizetype n = s.size();
    qsizetype i = 0;
    while (i < n) {
        const QChar c = s[i];
        const QChar next = i + 1 < n ? s[i + 1] : QChar();
        if (c == QLatin1Char('/') && next == QLatin1Char('/')) {
            while (i < n && s[i] != QLatin1Char('\n'))
                ++i;
            continue;
        }
        if (c == QLatin1Char('/') && next == QLatin1Char('*')) {
            i += 2;
            while (i + 1 < n && !(s[i] == QLatin1Char('*') && s[i + 1] == QLatin1Char('/'))) {
                if (s[i] == QLatin1Char('\n'))
                    out += QLatin1Char('\n');
                ++i;
            }
            i += 2;
            out += QLatin1Char(' ');
            continue;
        }
        if (c == QLatin1Char('"')) {
            // R"delim( … )delim", also with an encoding prefix (u8R, uR, UR, LR).
            bool raw = i >= 1 && s[i - 1] == QLatin1Char('R');
            if (raw) {
                qsizetype q = i - 2;
                if (q >= 1 && s[q] == QLatin1Char('8') && s[q - 1] == QLatin1Char('u'))
                    q -= 2;
                else if (q >= 0 && (s[q] == QLatin1Char('u') || s[q] == QLatin1Char('U') || s[q] == QLatin1Char('L')))
                    q -= 1;
                raw = q < 0 || !isIdentChar(s[q]);
            }
            if (raw) {
                const qsizetype open = s.indexOf(QLatin1Char('('), i + 1);
                const QString close = open < 0 ? QString() : QLatin1Char(')') + s.mid(i + 1, open - i - 1) + QLatin1Char('"');
                const qsizetype end = open < 0 ? -1 : s.indexOf(close, open + 1);
                i = end < 0 ? n : end + close.size();
            } else {
                ++i;
                while (i < n && s[i] != QLatin1Char('"') && s[i] != QLatin1Char('\n'))
                    i += s[i] == QLatin1Char('\\') ? 2 : 1;
                ++i;
            }
            out += QLatin1String("\"\"");
            continue;
        }
        if (c == QLatin1Char('\'')) {
            // A digit separator (1'000'000) follows a number; a character literal anything else.
            qsizetype start = i;
            while (start > 0 && isIdentChar(s[start - 1]))
                --start;
            if (start < i && s[start].isDigit()) {
                ++i;
                continue;
            }
            ++i;
            while (i < n && s[i] != QLatin1Char('\'') && s[i] != QLatin1Char('\n'))
                i += s[i] == QLatin1Char('\\') ? 2 : 1;
            ++i;
            out += QLatin1Char(' ');
            continue;
        }
        out += c;
        ++i;
    }
    return out;
}

QStringList tokens(const QString &code)
{
    QStringList out;
    const qsizetype n = code.size();
    for (qsizetype i = 0; i < n;) {
        const QChar c = code[i];
        if (c.isSpace()) {
            ++i;
        } else if (c.isLetter() || c == QLatin1Char('_')) {
            const qsizetype start = i;
            while (i < n && isIdentChar(code[i]))
                ++i;
            out << code.mid(start, i - start);
        } else if (c.isDigit()) {
            while (i < n && (isIdentChar(code[i]) || code[i] == QLatin1Char('.')))
                ++i;
            out << QStringLiteral("0");
        } else if (c == QLatin1Char(':') && i + 1 < n && code[i + 1] == QLatin1Char(':')) {
            out << QStringLiteral("::");
            i += 2;
        } else {
            out << QString(c);
            ++i;
        }
    }
    return out;
}

bool isIdentifier(const QString &t)
{
    return !t.isEmpty() && (t[0].isLetter() || t[0] == QLatin1Char('_'));
}

} // namespace

RiskClass riskClass(int severity, int probability)
{
    const int r = severity * probability;
    if (r <= 4)
        return RiskClass::Acceptable;
    if (r <= 10)
        return RiskClass::Alarp;
    return RiskClass::Unacceptable;
}

QString describe(RiskClass c)
{
    switch (c) {
    case RiskClass::Acceptable: return QStringLiteral("acceptable");
    case RiskClass::Alarp: return QStringLiteral("ALARP");
    case RiskClass::Unacceptable: return QStringLiteral("unacceptable");
    }
    return QStringLiteral("?");
}

std::optional<RiskClass> parseRiskClass(const QString &word)
{
    for (RiskClass c : {RiskClass::Acceptable, RiskClass::Alarp, RiskClass::Unacceptable})
        if (word.compare(describe(c), Qt::CaseInsensitive) == 0)
            return c;
    return std::nullopt;
}

QStringList hazardColumns()
{
    return {QStringLiteral("id"),
            QStringLiteral("hazard"),
            QStringLiteral("cause"),
            QStringLiteral("effect on the patient"),
            QStringLiteral("severity (1–5)"),
            QStringLiteral("probability before (1–5)"),
            QStringLiteral("mitigation (where in the code)"),
            QStringLiteral("verified by"),
            QStringLiteral("residual")};
}

QList<Reference> parseReferences(const QString &cell)
{
    static const QRegularExpression br(QStringLiteral("<br\\s*/?>"), QRegularExpression::CaseInsensitiveOption);
    static const QRegularExpression separators(QStringLiteral("[,;\\s]+"));
    static const QRegularExpression test(QStringLiteral("^(tst_[A-Za-z0-9_]+)::([A-Za-z_][A-Za-z0-9_]*)$"));
    static const QRegularExpression scenario(QStringLiteral("^scenario:([A-Za-z0-9_.-]+)$"));
    QString text = cell;
    text.replace(br, QStringLiteral(" "));
    text.remove(QLatin1Char('`'));
    QList<Reference> out;
    for (const QString &token : text.split(separators, Qt::SkipEmptyParts)) {
        Reference r;
        r.text = token;
        if (const auto m = test.match(token); m.hasMatch()) {
            r.kind = Reference::Kind::Test;
            r.suite = m.captured(1);
            r.function = m.captured(2);
        } else if (const auto s = scenario.match(token); s.hasMatch()) {
            r.kind = Reference::Kind::Scenario;
            r.scenario = s.captured(1);
        }
        out << r;
    }
    return out;
}

std::optional<Residual> parseResidual(const QString &cell)
{
    static const QRegularExpression re(
        QStringLiteral("^\\**\\s*(acceptable|ALARP|unacceptable)\\s*\\**\\s*\\(\\s*P\\s*([0-9])\\s*(?:→|->)\\s*([0-9])\\s*,"
                       "\\s*R\\s*([0-9]+)\\s*(?:→|->)\\s*([0-9]+)\\s*\\)\\s*[:.—–-]?\\s*(.*)$"),
        QRegularExpression::CaseInsensitiveOption | QRegularExpression::DotMatchesEverythingOption);
    const QRegularExpressionMatch m = re.match(cell.trimmed());
    if (!m.hasMatch())
        return std::nullopt;
    Residual r;
    r.riskClass = *parseRiskClass(m.captured(1));
    r.probabilityBefore = m.captured(2).toInt();
    r.probabilityAfter = m.captured(3).toInt();
    r.riskBefore = m.captured(4).toInt();
    r.riskAfter = m.captured(5).toInt();
    r.note = m.captured(6).trimmed();
    return r;
}

QString Problem::text() const
{
    return reference.isEmpty() ? QStringLiteral("%1: %2").arg(where, message) : QStringLiteral("%1: %2: %3").arg(where, reference, message);
}

QList<Problem> checkHazardLog(const QString &log, const Evidence &evidence)
{
    const Table t = parseTable(log);
    QList<Problem> out = t.problems;
    if (!t.found) {
        out << Problem{QStringLiteral("hazard log"), QString(),
                       QStringLiteral("no table with the columns | %1 |").arg(hazardColumns().join(QStringLiteral(" | ")))};
        return out;
    }
    if (t.rows.isEmpty())
        out << Problem{lineRef(t.headerLine), QString(), QStringLiteral("the hazard table has no rows")};

    static const QRegularExpression idRe(QStringLiteral("^HZ-[0-9]{3}$"));
    QHash<QString, int> seen; // id → line
    for (const Row &row : t.rows) {
        const QString id = row.cells.value(ColId);
        const bool idOk = idRe.match(id).hasMatch();
        const QString where = idOk ? id : lineRef(row.line);
        if (row.cells.size() != ColumnCount) {
            out << Problem{where, QString(), QStringLiteral("%1 cells, the table has %2 columns").arg(row.cells.size()).arg(int(ColumnCount))};
            continue;
        }
        if (!idOk)
            out << Problem{where, QString(), QStringLiteral("id \"%1\" is not HZ-NNN").arg(id)};
        else if (seen.contains(id))
            out << Problem{where, QString(), QStringLiteral("duplicate id (also on line %1)").arg(seen.value(id))};
        else
            seen.insert(id, row.line);
        for (const Column c : {ColHazard, ColCause, ColEffect})
            if (row.cells[c].isEmpty())
                out << Problem{where, QString(), QStringLiteral("empty \"%1\"").arg(hazardColumns()[c])};
        const std::optional<int> severity = scale(row.cells[ColSeverity]);
        if (!severity)
            out << Problem{where, QString(), QStringLiteral("severity \"%1\" is not 1..5").arg(row.cells[ColSeverity])};
        const std::optional<int> probability = scale(row.cells[ColProbability]);
        if (!probability)
            out << Problem{where, QString(), QStringLiteral("probability before \"%1\" is not 1..5").arg(row.cells[ColProbability])};
        checkMitigation(where, row.cells[ColMitigation], evidence, out);
        checkReferences(where, row.cells[ColVerifiedBy], evidence, out);
        checkResidual(where, row.cells[ColResidual], severity, probability, out);
    }
    return out;
}

LogSummary summarise(const QString &log)
{
    LogSummary s;
    for (const Row &row : parseTable(log).rows) {
        if (row.cells.size() != ColumnCount)
            continue;
        ++s.hazards;
        for (const Reference &r : parseReferences(row.cells[ColVerifiedBy])) {
            s.testReferences += r.kind == Reference::Kind::Test;
            s.scenarioReferences += r.kind == Reference::Kind::Scenario;
        }
        const auto severity = scale(row.cells[ColSeverity]);
        const auto probability = scale(row.cells[ColProbability]);
        if (severity && probability)
            ++s.before[static_cast<std::size_t>(riskClass(*severity, *probability))];
        if (const auto r = parseResidual(row.cells[ColResidual]))
            ++s.after[static_cast<std::size_t>(r->riskClass)];
    }
    return s;
}

QStringList testFunctions(const QString &cppSource)
{
    const QStringList t = tokens(stripCpp(cppSource));
    QStringList out;
    int depth = 0;
    int sectionDepth = -1; // depth of the class body whose private slots section is open
    const auto at = [&](qsizetype k) { return k < t.size() ? t[k] : QString(); };
    for (qsizetype k = 0; k < t.size(); ++k) {
        const QString &w = t[k];
        if (w == QLatin1String("{")) {
            ++depth;
            continue;
        }
        if (w == QLatin1String("}")) {
            --depth;
            if (depth < sectionDepth)
                sectionDepth = -1;
            continue;
        }
        if (w == QLatin1String("public") || w == QLatin1String("protected") || w == QLatin1String("private")
            || w == QLatin1String("signals") || w == QLatin1String("Q_SIGNALS")) {
            qsizetype k2 = k + 1;
            const bool slotsWord = at(k2) == QLatin1String("slots") || at(k2) == QLatin1String("Q_SLOTS");
            if (slotsWord)
                ++k2;
            if (at(k2) == QLatin1String(":")) { // an access label (not "::", not a base class)
                if (depth == sectionDepth)
                    sectionDepth = -1;
                if (w == QLatin1String("private") && slotsWord)
                    sectionDepth = depth;
                k = k2;
                continue;
            }
        }
        if (depth == sectionDepth && w == QLatin1String("void") && isIdentifier(at(k + 1)) && at(k + 2) == QLatin1String("(")) {
            const QString name = at(k + 1);
            if (!name.endsWith(QLatin1String("_data")) && !isSpecialFunction(name) && !out.contains(name))
                out << name;
        }
    }
    return out;
}

CTestFile parseCTestFile(const QString &text)
{
    static const QRegularExpression addTest(
        QStringLiteral("^\\s*add_test\\(\\s*(?:\\[(=*)\\[(.*?)\\]\\1\\]|\"([^\"]*)\"|([^\\s\")]+))"));
    static const QRegularExpression subdirs(QStringLiteral("^\\s*subdirs\\(\\s*(?:\"([^\"]*)\"|([^\\s\")]+))\\s*\\)"));
    CTestFile f;
    for (const QString &line : text.split(QLatin1Char('\n'))) {
        if (const auto m = addTest.match(line); m.hasMatch()) {
            for (int g : {2, 3, 4})
                if (m.capturedLength(g) > 0) {
                    f.tests << m.captured(g);
                    break;
                }
        } else if (const auto s = subdirs.match(line); s.hasMatch()) {
            f.subdirs << (s.capturedLength(1) > 0 ? s.captured(1) : s.captured(2));
        }
    }
    return f;
}

std::array<std::array<std::optional<RiskClass>, 5>, 5> parseRiskMatrix(const QString &readme)
{
    std::array<std::array<std::optional<RiskClass>, 5>, 5> m{};
    static const QRegularExpression severityCell(QStringLiteral("^\\**([1-5])\\b"));
    static const QRegularExpression classCell(QStringLiteral("^\\**\\s*(acceptable|ALARP|unacceptable)\\b"),
                                              QRegularExpression::CaseInsensitiveOption);
    bool inMatrix = false;
    for (const QString &raw : readme.split(QLatin1Char('\n'))) {
        const QString line = raw.trimmed();
        if (!line.startsWith(QLatin1Char('|'))) {
            inMatrix = false;
            continue;
        }
        const QStringList cells = splitRow(line);
        if (cells.value(0).contains(QStringLiteral("P →"))) {
            inMatrix = true;
            continue;
        }
        if (!inMatrix || isSeparatorRow(cells))
            continue;
        const auto s = severityCell.match(cells.value(0));
        if (!s.hasMatch())
            continue;
        const int severity = s.captured(1).toInt();
        for (int p = 1; p <= 5 && p < cells.size(); ++p)
            if (const auto c = classCell.match(cells[p]); c.hasMatch())
                m[static_cast<std::size_t>(severity - 1)][static_cast<std::size_t>(p - 1)] = parseRiskClass(c.captured(1));
    }
    return m;
}

Evidence loadEvidence(const QString &sourceDir, const QString &buildDir, QStringList *errors)
{
    Evidence e;
    const QDir source(sourceDir);
    bool ok = false;
    for (QDirIterator it(source.filePath(QStringLiteral("tests")), {QStringLiteral("tst_*.cpp")}, QDir::Files,
                         QDirIterator::Subdirectories);
         it.hasNext();) {
        const QString path = it.next();
        const QString name = QFileInfo(path).completeBaseName();
        const QString text = readText(path, &ok);
        if (!ok)
            errors->append(QStringLiteral("cannot read %1").arg(path));
        if (e.testSources.contains(name))
            errors->append(QStringLiteral("two test sources named %1.cpp under tests/").arg(name));
        e.testSources.insert(name, text);
        e.testFunctions.insert(name, testFunctions(text));
    }
    const QDir scenarios(source.filePath(QStringLiteral("resources/scenarios")));
    for (const QString &f : scenarios.entryList(QDir::Files))
        e.scenarios.insert(f);
    for (const char *area : {"core", "drivers", "ui", "app"}) {
        for (QDirIterator it(source.filePath(QLatin1String(area)), {QStringLiteral("*.cpp"), QStringLiteral("*.h")}, QDir::Files,
                             QDirIterator::Subdirectories);
             it.hasNext();) {
            const QString path = it.next();
            const QString text = readText(path, &ok);
            if (!ok)
                errors->append(QStringLiteral("cannot read %1").arg(path));
            e.codeFiles.insert(source.relativeFilePath(path), text);
        }
    }
    // The build directory's CTestTestfile.cmake and those of its subdirs(), depth first.
    QStringList pending{QDir(buildDir).filePath(QStringLiteral("CTestTestfile.cmake"))};
    int files = 0;
    while (!pending.isEmpty() && files < 256) {
        const QString path = pending.takeFirst();
        const QString text = readText(path, &ok);
        if (!ok) {
            if (files == 0)
                errors->append(QStringLiteral("cannot read %1: configure the build directory first").arg(path));
            continue; // CMake lists subdirectories that hold no tests and have no file
        }
        ++files;
        const CTestFile f = parseCTestFile(text);
        for (const QString &t : f.tests)
            e.registeredTests.insert(t);
        const QDir dir = QFileInfo(path).dir();
        for (const QString &sub : f.subdirs)
            pending << QDir(dir.filePath(sub)).filePath(QStringLiteral("CTestTestfile.cmake"));
    }
    return e;
}

} // namespace sc::safety
