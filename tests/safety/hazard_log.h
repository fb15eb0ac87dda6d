#pragma once
/// \file hazard_log.h
/// The checks behind the hazard log (docs/safety/hazards.md; the method is docs/safety/README.md).
/// Everything that decides is a pure function over text and an `Evidence` value, so that
/// tests/safety/hazard_trace.cpp can feed it bad tables and prove that each check fails.
/// Only `loadEvidence()` reads files.

#include <QHash>
#include <QList>
#include <QSet>
#include <QString>
#include <QStringList>

#include <array>
#include <optional>

namespace sc::safety {

/// Risk classes of docs/safety/README.md.
enum class RiskClass { Acceptable, Alarp, Unacceptable };

/// The class of severity × probability (both 1..5): ≤ 4 acceptable, 5..10 ALARP, ≥ 12 unacceptable.
RiskClass riskClass(int severity, int probability);
/// "acceptable", "ALARP", "unacceptable".
QString describe(RiskClass c);
/// The class named by \a word (as describe() writes it), or nothing.
std::optional<RiskClass> parseRiskClass(const QString &word);

/// The hazard table's columns, exactly and in order.
QStringList hazardColumns();

/// One reference of a "verified by" cell: `tst_name::function` or `scenario:FILE`.
struct Reference {
    enum class Kind { Test, Scenario, Invalid };
    Kind kind = Kind::Invalid;
    QString text;     ///< as written, without backticks
    QString suite;    ///< tst_name (Test)
    QString function; ///< the Qt Test function (Test)
    QString scenario; ///< file name under resources/scenarios/ (Scenario)
};
/// The references of a cell, separated by commas, semicolons, `<br>` or spaces; backticks ignored.
QList<Reference> parseReferences(const QString &cell);

/// The residual cell: `CLASS (P before→after, R before→after): note`, e.g.
/// `ALARP (P 3→2, R 12→8): the self-test (#16) …`. `->` may stand for `→`; the class may be bold.
struct Residual {
    RiskClass riskClass = RiskClass::Acceptable;
    int probabilityBefore = 0; ///< 1..5
    int probabilityAfter = 0;  ///< 1..5
    int riskBefore = 0;        ///< severity × probabilityBefore, as written
    int riskAfter = 0;         ///< severity × probabilityAfter, as written
    QString note;
};
std::optional<Residual> parseResidual(const QString &cell);

/// What the repository holds, as far as the log refers to it.
struct Evidence {
    QHash<QString, QStringList> testFunctions; ///< tst_name → its Qt Test functions (testFunctions())
    QHash<QString, QString> testSources;       ///< tst_name → the text of tests/**/tst_name.cpp
    QSet<QString> registeredTests;             ///< every CTest name of the build directory
    QSet<QString> scenarios;                   ///< file names in resources/scenarios/
    QHash<QString, QString> codeFiles;         ///< "core/src/supervisor.cpp" → its text (core, drivers, ui, app)
};

/// One thing wrong with the log: where (the row's id, or "line N"), which reference, what.
struct Problem {
    QString where;
    QString reference;
    QString message;
    QString text() const; ///< "HZ-003: tst_x::y: message"
};

/// Every check of docs/safety/README.md ("What hazard_trace checks") on the markdown \a log.
QList<Problem> checkHazardLog(const QString &log, const Evidence &evidence);

/// Summary figures of a log that passed: rows, references, and the classes before and after.
struct LogSummary {
    int hazards = 0;
    int testReferences = 0;
    int scenarioReferences = 0;
    std::array<int, 3> before{}; ///< hazards per class before mitigation, indexed by RiskClass
    std::array<int, 3> after{};  ///< hazards per class after mitigation
};
LogSummary summarise(const QString &log);

/// The Qt Test functions of a test source: the functions declared or defined in the
/// `private slots:` sections of its classes (Qt Test runs private slots), without the `_data`
/// functions and without initTestCase, cleanupTestCase, init and cleanup.
QStringList testFunctions(const QString &cppSource);

/// A CTestTestfile.cmake: the names of its add_test() calls and the directories of its subdirs().
struct CTestFile {
    QStringList tests;
    QStringList subdirs;
};
CTestFile parseCTestFile(const QString &text);

/// The risk matrix as docs/safety/README.md writes it: [severity − 1][probability − 1] → class,
/// nothing where the README has no cell. Rows are the lines whose first cell starts with the
/// severity digit, under a header whose first cell contains "P →".
std::array<std::array<std::optional<RiskClass>, 5>, 5> parseRiskMatrix(const QString &readme);

/// Reads the evidence: tests/**/tst_*.cpp under \a sourceDir, resources/scenarios/, the code of
/// core/, drivers/, ui/ and app/, and the CTestTestfile.cmake files of \a buildDir (recursively
/// through subdirs()). What cannot be read is appended to \a errors.
Evidence loadEvidence(const QString &sourceDir, const QString &buildDir, QStringList *errors);

} // namespace sc::safety
