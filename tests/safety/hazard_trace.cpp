// hazard_trace: the hazard log (docs/safety/hazards.md) is traced to code and to tests that exist
// and run. The checks are pure functions (hazard_log.h); the bad tables below prove each can fail.
// Method and matrix: docs/safety/README.md.
#include "hazard_log.h"

#include <QFile>
#include <QtTest>

using namespace sc::safety;

namespace {

QString readFile(const QString &path)
{
    QFile f(path);
    if (!f.open(QIODevice::ReadOnly))
        return QString();
    return QString::fromUtf8(f.readAll());
}

QString sourcePath(const char *relative)
{
    return QStringLiteral(SURGEON_SOURCE_DIR "/") + QLatin1String(relative);
}

/// A small repository for the tables below: tst_alpha is registered and runs demo.scn, tst_gamma
/// exists but CTest does not know it, orphan.scn is run by no test.
Evidence fakeEvidence()
{
    Evidence e;
    e.testFunctions.insert(QStringLiteral("tst_alpha"), {QStringLiteral("works"), QStringLiteral("holds")});
    e.testSources.insert(QStringLiteral("tst_alpha"), QStringLiteral("void works() { run(\"demo.scn\"); }"));
    e.testFunctions.insert(QStringLiteral("tst_gamma"), {QStringLiteral("runs")});
    e.testSources.insert(QStringLiteral("tst_gamma"), QStringLiteral("void runs() { run(\"gamma-only.scn\"); }"));
    e.registeredTests = {QStringLiteral("tst_alpha"), QStringLiteral("hazard_trace")};
    e.scenarios = {QStringLiteral("demo.scn"), QStringLiteral("orphan.scn"), QStringLiteral("gamma-only.scn")};
    e.codeFiles.insert(QStringLiteral("core/src/alpha.cpp"), QStringLiteral("void Alpha::stop()\n{\n}\n"));
    e.codeFiles.insert(QStringLiteral("ui/src/beta.h"), QStringLiteral("struct Beta {\n    void go() {}\n};\n"));
    return e;
}

QStringList goodCells()
{
    return {QStringLiteral("HZ-001"),
            QStringLiteral("the robot moves"),
            QStringLiteral("a cause"),
            QStringLiteral("an injury"),
            QStringLiteral("3"),
            QStringLiteral("3"),
            QStringLiteral("`core/src/alpha.cpp` `Alpha::stop`"),
            QStringLiteral("tst_alpha::works, scenario:demo.scn"),
            QStringLiteral("ALARP (P 3→2, R 9→6): a note")};
}

QString header(const QStringList &columns = hazardColumns())
{
    QString h = QStringLiteral("| ") + columns.join(QStringLiteral(" | ")) + QStringLiteral(" |\n|");
    for (qsizetype i = 0; i < columns.size(); ++i)
        h += QStringLiteral("---|");
    return h + QLatin1Char('\n');
}

QString row(const QStringList &cells)
{
    return QStringLiteral("| ") + cells.join(QStringLiteral(" | ")) + QStringLiteral(" |\n");
}

/// The header (lines 1–2) and one row (line 3) with cell \a column replaced by \a value.
QString tableWith(int column, const QString &value)
{
    QStringList cells = goodCells();
    cells[column] = value;
    return header() + row(cells);
}

QString tableWithResidual(const QString &severity, const QString &probability, const QString &residual)
{
    QStringList cells = goodCells();
    cells[4] = severity;
    cells[5] = probability;
    cells[8] = residual;
    return header() + row(cells);
}

QString joined(const QList<Problem> &problems)
{
    QStringList lines;
    for (const Problem &p : problems)
        lines << p.text();
    return lines.join(QLatin1Char('\n'));
}

} // namespace

class HazardTrace : public QObject {
    Q_OBJECT

    Evidence m_evidence;
    QStringList m_errors;

private slots:
    void initTestCase()
    {
        m_evidence = loadEvidence(QStringLiteral(SURGEON_SOURCE_DIR), QStringLiteral(SURGEON_BUILD_DIR), &m_errors);
    }

    // --- the real log ----------------------------------------------------------------------

    void evidenceIsRead()
    {
        QVERIFY2(m_errors.isEmpty(), qPrintable(m_errors.join(QLatin1Char('\n'))));
        // Not vacuous: the suites, their functions, CTest's list and the scenarios were found.
        QVERIFY(m_evidence.testFunctions.size() >= 20);
        QVERIFY(m_evidence.registeredTests.contains(QStringLiteral("tst_supervisor")));
        QVERIFY(m_evidence.registeredTests.contains(QStringLiteral("hazard_trace")));
        QVERIFY(m_evidence.scenarios.contains(QStringLiteral("limits-demo.scn")));
        QVERIFY(m_evidence.codeFiles.contains(QStringLiteral("core/src/supervisor.cpp")));
        // Slots defined in the class and slots declared there and defined outside.
        const QStringList supervisor = m_evidence.testFunctions.value(QStringLiteral("tst_supervisor"));
        QVERIFY(supervisor.contains(QStringLiteral("estopIsLatched")));
        QVERIFY(!supervisor.contains(QStringLiteral("requestInEveryState_data")));
        QVERIFY(m_evidence.testFunctions.value(QStringLiteral("tst_plc_client")).contains(QStringLiteral("secondMasterIsRefused")));
        // Helpers of other classes in the same file are not test functions.
        QVERIFY(!m_evidence.testFunctions.value(QStringLiteral("tst_control_cycle")).contains(QStringLiteral("tick")));
        QVERIFY(!m_evidence.testFunctions.value(QStringLiteral("tst_console_e2e")).contains(QStringLiteral("initTestCase")));
    }

    void hazardLogIsTraced()
    {
        const QString log = readFile(sourcePath("docs/safety/hazards.md"));
        QVERIFY2(!log.isEmpty(), "docs/safety/hazards.md is missing or empty");
        const QList<Problem> problems = checkHazardLog(log, m_evidence);
        const LogSummary s = summarise(log);
        auto classes = [](const std::array<int, 3> &n) {
            return QStringLiteral("%1 acceptable, %2 ALARP, %3 unacceptable").arg(n[0]).arg(n[1]).arg(n[2]);
        };
        qInfo("%d hazards, %d test and %d scenario references; before mitigation: %s; after: %s", s.hazards,
              s.testReferences, s.scenarioReferences, qPrintable(classes(s.before)), qPrintable(classes(s.after)));
        QVERIFY2(problems.isEmpty(), qPrintable(QStringLiteral("%1 problem(s) in docs/safety/hazards.md:\n").arg(problems.size())
                                                + joined(problems)));
    }

    void readmeMatrixIsTheCheck()
    {
        const QString readme = readFile(sourcePath("docs/safety/README.md"));
        QVERIFY2(!readme.isEmpty(), "docs/safety/README.md is missing or empty");
        const auto matrix = parseRiskMatrix(readme);
        for (int s = 1; s <= 5; ++s)
            for (int p = 1; p <= 5; ++p) {
                const auto cell = matrix[static_cast<std::size_t>(s - 1)][static_cast<std::size_t>(p - 1)];
                const QString where = QStringLiteral("README matrix S%1 × P%2").arg(s).arg(p);
                QVERIFY2(cell.has_value(), qPrintable(where + QStringLiteral(": no class")));
                QVERIFY2(*cell == riskClass(s, p), qPrintable(where + QStringLiteral(": README says %1, hazard_trace %2")
                                                                          .arg(describe(*cell), describe(riskClass(s, p)))));
            }
    }

    // --- the checks themselves ------------------------------------------------------------

    void riskClasses_data()
    {
        QTest::addColumn<int>("severity");
        QTest::addColumn<int>("probability");
        QTest::addColumn<QString>("expected");
        QTest::newRow("1×1") << 1 << 1 << "acceptable";
        QTest::newRow("2×2") << 2 << 2 << "acceptable";
        QTest::newRow("4×1") << 4 << 1 << "acceptable";
        QTest::newRow("5×1") << 5 << 1 << "ALARP";
        QTest::newRow("1×5") << 1 << 5 << "ALARP";
        QTest::newRow("3×3") << 3 << 3 << "ALARP";
        QTest::newRow("2×5") << 2 << 5 << "ALARP";
        QTest::newRow("3×4") << 3 << 4 << "unacceptable";
        QTest::newRow("4×3") << 4 << 3 << "unacceptable";
        QTest::newRow("5×5") << 5 << 5 << "unacceptable";
    }
    void riskClasses()
    {
        QFETCH(int, severity);
        QFETCH(int, probability);
        QFETCH(QString, expected);
        QCOMPARE(describe(riskClass(severity, probability)), expected);
        QCOMPARE(parseRiskClass(expected), riskClass(severity, probability));
    }

    void badTablesFail_data()
    {
        QTest::addColumn<QString>("table");
        QTest::addColumn<QString>("expected"); // in the one problem reported (or in one of them)
        QTest::addColumn<int>("count");        // how many problems exactly
        const QString h = header();
        const QString good = row(goodCells());

        // "verified by"
        QTest::newRow("no verified by") << tableWith(7, QString()) << "HZ-001: no \"verified by\"" << 1;
        QTest::newRow("unknown function") << tableWith(7, QStringLiteral("tst_alpha::flies"))
                                          << "HZ-001: tst_alpha::flies: no test function flies in the private slots" << 1;
        QTest::newRow("a _data function") << tableWith(7, QStringLiteral("tst_alpha::works_data"))
                                          << "HZ-001: tst_alpha::works_data: works_data is a _data function" << 1;
        QTest::newRow("initTestCase") << tableWith(7, QStringLiteral("tst_alpha::initTestCase"))
                                      << "HZ-001: tst_alpha::initTestCase: initTestCase prepares or cleans up" << 1;
        QTest::newRow("unknown suite") << tableWith(7, QStringLiteral("tst_omega::works"))
                                       << "HZ-001: tst_omega::works: no tests/**/tst_omega.cpp" << 1;
        QTest::newRow("unregistered test") << tableWith(7, QStringLiteral("tst_gamma::runs"))
                                           << "HZ-001: tst_gamma::runs: tst_gamma is not registered with CTest" << 1;
        QTest::newRow("missing scenario") << tableWith(7, QStringLiteral("scenario:absent.scn"))
                                          << "HZ-001: scenario:absent.scn: no resources/scenarios/absent.scn" << 1;
        QTest::newRow("scenario no test runs") << tableWith(7, QStringLiteral("scenario:orphan.scn"))
                                               << "HZ-001: scenario:orphan.scn: run by no registered test" << 1;
        QTest::newRow("scenario run by an unregistered test") << tableWith(7, QStringLiteral("scenario:gamma-only.scn"))
                                                              << "HZ-001: scenario:gamma-only.scn: run by no registered test" << 1;
        QTest::newRow("prose among the references") << tableWith(7, QStringLiteral("tst_alpha::works, TBD"))
                                                    << "HZ-001: TBD: not a reference" << 1;
        QTest::newRow("a path, not a scenario name") << tableWith(7, QStringLiteral("scenario:../demo.scn"))
                                                     << "HZ-001: scenario:../demo.scn: not a reference" << 1;

        // id, scales, text
        QTest::newRow("bad id") << tableWith(0, QStringLiteral("HZ-1")) << "line 3: id \"HZ-1\" is not HZ-NNN" << 1;
        QTest::newRow("lower-case id") << tableWith(0, QStringLiteral("hz-001")) << "line 3: id \"hz-001\" is not HZ-NNN" << 1;
        QTest::newRow("duplicate id") << h + good + good << "HZ-001: duplicate id (also on line 3)" << 1;
        QTest::newRow("severity 0") << tableWith(4, QStringLiteral("0")) << "HZ-001: severity \"0\" is not 1..5" << 1;
        QTest::newRow("severity 6") << tableWith(4, QStringLiteral("6")) << "HZ-001: severity \"6\" is not 1..5" << 1;
        QTest::newRow("severity in words") << tableWith(4, QStringLiteral("high")) << "HZ-001: severity \"high\" is not 1..5" << 1;
        QTest::newRow("probability 9") << tableWith(5, QStringLiteral("9")) << "HZ-001: probability before \"9\" is not 1..5" << 1;
        QTest::newRow("empty hazard") << tableWith(1, QString()) << "HZ-001: empty \"hazard\"" << 1;
        QTest::newRow("empty effect") << tableWith(3, QString()) << "HZ-001: empty \"effect on the patient\"" << 1;

        // residual
        QTest::newRow("unacceptable without a note")
            << tableWithResidual(QStringLiteral("5"), QStringLiteral("4"), QStringLiteral("unacceptable (P 4→3, R 20→15)"))
            << "HZ-001: unacceptable after mitigation without a note" << 1;
        QTest::newRow("unacceptable with a word for a note")
            << tableWithResidual(QStringLiteral("5"), QStringLiteral("4"), QStringLiteral("unacceptable (P 4→3, R 20→15): later"))
            << "HZ-001: unacceptable after mitigation without a note" << 1;
        QTest::newRow("class does not match S×P") << tableWith(8, QStringLiteral("acceptable (P 3→2, R 9→6)"))
                                                  << "HZ-001: residual: class acceptable, but S × P = 6 is ALARP" << 1;
        QTest::newRow("R after miscounted") << tableWith(8, QStringLiteral("ALARP (P 3→2, R 9→8)"))
                                            << "HZ-001: residual: R after is 8, S × P = 3 × 2 = 6" << 1;
        QTest::newRow("R before miscounted") << tableWith(8, QStringLiteral("ALARP (P 3→2, R 12→6)"))
                                             << "HZ-001: residual: R before is 12, S × P = 3 × 3 = 9" << 1;
        QTest::newRow("P before is not the column") << tableWith(8, QStringLiteral("ALARP (P 4→2, R 9→6)"))
                                                    << "HZ-001: residual: P before is 4, the probability column says 3" << 1;
        QTest::newRow("mitigation raises P")
            << tableWith(8, QStringLiteral("unacceptable (P 3→4, R 9→12): a note long enough to say why it stays"))
            << "HZ-001: residual: P 4 after is above P 3 before" << 1;
        QTest::newRow("residual P 0") << tableWith(8, QStringLiteral("acceptable (P 3→0, R 9→0)"))
                                      << "HZ-001: residual probability 0 is not 1..5" << 1;
        QTest::newRow("residual in prose") << tableWith(8, QStringLiteral("low")) << "HZ-001: residual must read CLASS" << 1;
        QTest::newRow("unknown class") << tableWith(8, QStringLiteral("tolerable (P 3→2, R 9→6)"))
                                       << "HZ-001: residual must read CLASS" << 1;

        // mitigation
        QTest::newRow("mitigation names no file") << tableWith(6, QStringLiteral("the supervisor stops it"))
                                                  << "HZ-001: the mitigation names no file" << 1;
        QTest::newRow("mitigation file missing") << tableWith(6, QStringLiteral("`core/src/beta.cpp` `Beta::stop`"))
                                                 << "HZ-001: core/src/beta.cpp: no such file" << 1;
        QTest::newRow("mitigation function missing") << tableWith(6, QStringLiteral("`core/src/alpha.cpp` `Alpha::start`"))
                                                     << "HZ-001: Alpha::start: not found in core/src/alpha.cpp" << 1;
        QTest::newRow("mitigation function in another file") << tableWith(6, QStringLiteral("`ui/src/beta.h` `Alpha::stop`"))
                                                             << "HZ-001: Alpha::stop: not found in ui/src/beta.h" << 1;

        // the table's shape
        QStringList eight = goodCells();
        eight.removeLast();
        QTest::newRow("a row with 8 cells") << h + row(eight) << "HZ-001: 8 cells, the table has 9 columns" << 1;
        QTest::newRow("no table") << QStringLiteral("# Hazards\n\nNone yet.\n") << "hazard log: no table with the columns" << 1;
        QStringList renamed = hazardColumns();
        renamed[7] = QStringLiteral("verification");
        QTest::newRow("columns renamed") << header(renamed) + good << "line 1: a table with an id column whose columns are not exactly"
                                         << 2; // and so: no hazard table
        QTest::newRow("no rows") << h << "line 1: the hazard table has no rows" << 1;
        QTest::newRow("two tables") << h + good + QStringLiteral("\ntext\n\n") + h + row([] {
                                           QStringList c = goodCells();
                                           c[0] = QStringLiteral("HZ-002");
                                           return c;
                                       }())
                                    << "line 7: a second hazard table (the first is on line 1)" << 1;
    }
    void badTablesFail()
    {
        QFETCH(QString, table);
        QFETCH(QString, expected);
        QFETCH(int, count);
        const QList<Problem> problems = checkHazardLog(table, fakeEvidence());
        const QString all = joined(problems);
        QVERIFY2(problems.size() == count, qPrintable(QStringLiteral("%1 problem(s), expected %2:\n%3").arg(problems.size()).arg(count).arg(all)));
        bool named = false;
        for (const Problem &p : problems)
            named = named || p.text().contains(expected);
        QVERIFY2(named, qPrintable(QStringLiteral("no problem says \"%1\":\n%2").arg(expected, all)));
    }

    void goodTablesPass_data()
    {
        QTest::addColumn<QString>("table");
        QTest::newRow("the good row") << header() + row(goodCells());
        QTest::newRow("backticks and <br>") << tableWith(7, QStringLiteral("`tst_alpha::works`<br>`tst_alpha::holds`; `scenario:demo.scn`"));
        QTest::newRow("unacceptable with a note")
            << tableWithResidual(QStringLiteral("5"), QStringLiteral("4"),
                                 QStringLiteral("unacceptable (P 4→3, R 20→15): no test hangs the GUI yet, see the issue"));
        QTest::newRow("bold class, -> and a dash") << tableWith(8, QStringLiteral("**ALARP** (P 3->2, R 9->6) — a note"));
        QTest::newRow("acceptable without a note") << tableWith(8, QStringLiteral("acceptable (P 3→1, R 9→3)"));
        QTest::newRow("a method defined in its class") << tableWith(6, QStringLiteral("`ui/src/beta.h` `Beta::go`"));
        QTest::newRow("an escaped pipe") << tableWith(2, QStringLiteral("a \\| b"));
        QTest::newRow("text around the table") << QStringLiteral("# Hazards\n\nSee README.\n\n") + header() + row(goodCells())
                                                      + QStringLiteral("\nNotes below.\n");
    }
    void goodTablesPass()
    {
        QFETCH(QString, table);
        const QList<Problem> problems = checkHazardLog(table, fakeEvidence());
        QVERIFY2(problems.isEmpty(), qPrintable(joined(problems)));
    }

    void testFunctionsFromSource_data()
    {
        QTest::addColumn<QString>("source");
        QTest::addColumn<QStringList>("expected");
        QTest::newRow("bodies in the class")
            << QStringLiteral("class T : public QObject {\n Q_OBJECT\nprivate slots:\n void a() { if (x) { y(); } }\n"
                              " void b_data() { QTest::addColumn<int>(\"n\"); }\n void b() {}\n};\n")
            << QStringList{QStringLiteral("a"), QStringLiteral("b")};
        QTest::newRow("declared, defined outside")
            << QStringLiteral("class T : public QObject {\n Q_OBJECT\nprivate slots:\n void a();\n void b();\n};\n"
                              "void T::a() {}\nvoid T::b() { helper(); }\nvoid helper() {}\n")
            << QStringList{QStringLiteral("a"), QStringLiteral("b")};
        QTest::newRow("other sections")
            << QStringLiteral("class T : public QObject {\n Q_OBJECT\npublic:\n void notATest();\nprivate slots:\n void a();\n"
                              "private:\n void helper();\npublic slots:\n void pub();\nsignals:\n void s();\nprivate Q_SLOTS:\n void c();\n};\n")
            << QStringList{QStringLiteral("a"), QStringLiteral("c")};
        QTest::newRow("comments and literals")
            << QStringLiteral("class T : public QObject {\nprivate slots:\n // void commented() {}\n"
                              " void a() { QString s = \"} void fake() {\"; auto r = R\"x(void raw() { })x\"; char c = '}'; int n = 1'000; }\n"
                              " /* void b() {} */\n void d() {}\n};\n")
            << QStringList{QStringLiteral("a"), QStringLiteral("d")};
        QTest::newRow("local class in a slot")
            << QStringLiteral("class T : public QObject {\nprivate slots:\n void a() { struct L { void notSlot() {} }; }\n void b() {}\n};\n")
            << QStringList{QStringLiteral("a"), QStringLiteral("b")};
        QTest::newRow("prepare and clean up")
            << QStringLiteral("class T : public QObject {\nprivate slots:\n void initTestCase();\n void cleanupTestCase();\n"
                              " void init();\n void cleanup();\n void x();\n void initTestCase_data();\n};\n")
            << QStringList{QStringLiteral("x")};
        QTest::newRow("slots of no class end with it")
            << QStringLiteral("class T : public QObject {\nprivate slots:\n void a();\n};\nstruct Helper {\n void after();\n};\n")
            << QStringList{QStringLiteral("a")};
    }
    void testFunctionsFromSource()
    {
        QFETCH(QString, source);
        QFETCH(QStringList, expected);
        QCOMPARE(testFunctions(source), expected);
    }

    void ctestFileIsRead()
    {
        const CTestFile f = parseCTestFile(QStringLiteral(
            "# CMake generated Testfile\n"
            "add_test([=[tst_a]=] \"/build/tests/tst_a\")\n"
            "set_tests_properties([=[tst_a]=] PROPERTIES LABELS \"core\")\n"
            "add_test([==[odd]=]name]==] \"x\")\n"
            "add_test(old_style \"/bin/true\")\n"
            "add_test(\"quoted name\" cmd)\n"
            "subdirs(\"core\")\n"
            "subdirs(tests)\n"));
        QCOMPARE(f.tests, (QStringList{QStringLiteral("tst_a"), QStringLiteral("odd]=]name"), QStringLiteral("old_style"),
                                       QStringLiteral("quoted name")}));
        QCOMPARE(f.subdirs, (QStringList{QStringLiteral("core"), QStringLiteral("tests")}));
    }

    void referencesAreParsed()
    {
        const QList<Reference> r = parseReferences(QStringLiteral("`tst_a::b`, scenario:x.scn<br/>tst_c::d_e; oops"));
        QCOMPARE(r.size(), 4);
        QCOMPARE(r[0].kind, Reference::Kind::Test);
        QCOMPARE(r[0].suite, QStringLiteral("tst_a"));
        QCOMPARE(r[0].function, QStringLiteral("b"));
        QCOMPARE(r[1].kind, Reference::Kind::Scenario);
        QCOMPARE(r[1].scenario, QStringLiteral("x.scn"));
        QCOMPARE(r[2].function, QStringLiteral("d_e"));
        QCOMPARE(r[3].kind, Reference::Kind::Invalid);
        QVERIFY(parseReferences(QStringLiteral("  ")).isEmpty());
    }
};

QTEST_APPLESS_MAIN(HazardTrace)
#include "hazard_trace.moc"
