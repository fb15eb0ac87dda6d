// The technician's Validation page offscreen: a fabricated output folder (summary.json and the
// runs' PNGs drawn by the real plot renderer) shows as the result table and the scaled plot; the
// controls ask for a run; a missing or foreign summary is refused with a message.
#include "validation_plot.h"

#include "sc/ui/technician/validation_page.h"

#include <QApplication>
#include <QCheckBox>
#include <QComboBox>
#include <QDir>
#include <QFile>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QLabel>
#include <QPlainTextEdit>
#include <QPushButton>
#include <QSignalSpy>
#include <QTableView>
#include <QTemporaryDir>
#include <QTest>

#include <cmath>

using namespace sc;

namespace {

QJsonObject figure(const char *criterion, double value, double tolerance)
{
    // The figure judged is `criterion`; the other statistic is there too (rms ≤ max).
    const bool isMax = QLatin1String(criterion) == QLatin1String("max");
    return QJsonObject{{QStringLiteral("criterion"), QLatin1String(criterion)},
                       {QStringLiteral("rms"), isMax ? value / 2 : value},
                       {QStringLiteral("max"), isMax ? value : value * 2},
                       {QStringLiteral("tolerance"), tolerance},
                       {QStringLiteral("pass"), value <= tolerance}};
}

QJsonObject joint(const char *name, const char *unit, double pos, double posTol, double vel, double velTol, double acc,
                  double accTol)
{
    return QJsonObject{{QStringLiteral("joint"), QLatin1String(name)},
                       {QStringLiteral("unit"), QLatin1String(unit)},
                       {QStringLiteral("position"), figure("max", pos, posTol)},
                       {QStringLiteral("velocity"), figure("rms", vel, velTol)},
                       {QStringLiteral("acceleration"), figure("rms", acc, accTol)}};
}

QJsonObject step(int n, const char *joints, double planned, QJsonValue measured, double tol)
{
    return QJsonObject{{QStringLiteral("step"), n},
                       {QStringLiteral("joints"), QLatin1String(joints)},
                       {QStringLiteral("planned_s"), planned},
                       {QStringLiteral("measured_s"), measured},
                       {QStringLiteral("tolerance_s"), tol},
                       {QStringLiteral("pass"), measured.isDouble() && std::abs(measured.toDouble() - planned) <= tol}};
}

/// A trapezoid (rest, accelerate, cruise, decelerate, rest) sampled at 100 Hz, with the
/// "measured" curve lagging `lag` s behind; `offset` shifts the measured position.
app::ValidationSeries series(const QString &title, double lag, double offset)
{
    app::ValidationSeries s;
    s.title = title;
    const double v = 50.0, a = 100.0, d = 113.0, ta = v / a, tc = (d - v * ta) / v, T = 2 * ta + tc;
    auto sample = [&](double t, int q) {
        t -= 0.3;
        if (t <= 0)
            return q == 0 ? 0.0 : 0.0;
        if (t < ta)
            return q == 0 ? 0.5 * a * t * t : q == 1 ? a * t : a;
        if (t < ta + tc)
            return q == 0 ? 0.5 * a * ta * ta + v * (t - ta) : q == 1 ? v : 0.0;
        if (t < T) {
            const double r = T - t;
            return q == 0 ? d - 0.5 * a * r * r : q == 1 ? a * r : -a;
        }
        return q == 0 ? d : 0.0;
    };
    for (int k = 0; k < 350; ++k)
        s.time.push_back(k * 0.01);
    for (int j = 0; j < 3; ++j)
        for (int q = 0; q < 3; ++q) {
            const double scale = 1.0 - 0.25 * j;
            for (double t : s.time) {
                s.planned[j][q].push_back(scale * sample(t, q));
                s.measured[j][q].push_back(scale * sample(t - lag, q) + (q == 0 && j == 1 ? offset : 0.0));
            }
        }
    return s;
}

/// Writes summary.json (a passing simultaneous run, a failing scurve run) and both PNGs.
void writeFolder(const QString &dir)
{
    QJsonArray runs;
    runs.append(QJsonObject{
        {QStringLiteral("name"), QStringLiteral("simultaneous")},
        {QStringLiteral("pass"), true},
        {QStringLiteral("joints"), QJsonArray{joint("q1", "deg", 0.0307, 0.2865, 0.0702, 0.5936, 2.70, 8.0),
                                              joint("q2", "mm", 0.129, 0.5, 0.268, 2.5, 7.54, 20.0),
                                              joint("q3", "mm", 0.0775, 0.5, 0.147, 1.5, 4.44, 12.0)}},
        {QStringLiteral("steps"), QJsonArray{step(1, "q1+q2", 2.672, 2.679, 0.103), step(2, "q3", 2.018, 2.019, 0.090)}},
        {QStringLiteral("tip"), QJsonObject{{QStringLiteral("distance_mm"), 0.0005}, {QStringLiteral("tolerance_mm"), 0.05},
                                            {QStringLiteral("pass"), true}}}});
    runs.append(QJsonObject{
        {QStringLiteral("name"), QStringLiteral("scurve")},
        {QStringLiteral("pass"), false},
        {QStringLiteral("joints"), QJsonArray{joint("q1", "deg", 0.031, 0.2865, 0.0693, 0.5936, 1.19, 8.0),
                                              joint("q2", "mm", 1.02, 0.5, 0.275, 2.5, 4.40, 20.0),
                                              joint("q3", "mm", 0.0775, 0.5, 0.102, 1.5, 1.60, 12.0)}},
        {QStringLiteral("steps"), QJsonArray{step(1, "q1+q2", 2.772, QJsonValue(), 0.105), step(2, "q3", 2.118, 2.119, 0.092)}},
        {QStringLiteral("tip"), QJsonObject{{QStringLiteral("distance_mm"), 0.903}, {QStringLiteral("tolerance_mm"), 0.05},
                                            {QStringLiteral("pass"), false}}}});
    const QJsonObject summary{{QStringLiteral("pass"), false},
                              {QStringLiteral("failures"), QJsonArray{QStringLiteral("scurve: q2 position max 1.02 mm > 0.5 mm")}},
                              {QStringLiteral("failing_joints"), QJsonArray{QStringLiteral("q2")}},
                              {QStringLiteral("runs"), runs}};
    QFile f(QDir(dir).filePath(QStringLiteral("summary.json")));
    QVERIFY(f.open(QIODevice::WriteOnly));
    f.write(QJsonDocument(summary).toJson());
    f.close();
    QString error;
    QVERIFY2(app::saveValidationPlot(series(QStringLiteral("Validation, simultaneous run: planned (solid) vs measured (dotted) — PASS"), 0.003, 0.0),
                                     QDir(dir).filePath(QStringLiteral("simultaneous.png")), &error),
             qPrintable(error));
    QVERIFY2(app::saveValidationPlot(series(QStringLiteral("Validation, scurve run: planned (solid) vs measured (dotted) — FAIL"), 0.003, 1.0),
                                     QDir(dir).filePath(QStringLiteral("scurve.png")), &error, QSize(1200, 900)),
             qPrintable(error));
}

/// The row of the table whose first cells are run, item, and figure starting with `figure`.
/// The text the table shows at row \a r, column \a c.
QString cell(const QTableView *t, int r, int c)
{
    return t->model()->index(r, c).data().toString();
}

} // namespace

class TestValidationPage : public QObject {
    Q_OBJECT
private slots:
    void showsTableAndPlot()
    {
        QTemporaryDir dir;
        writeFolder(dir.path());
        if (QTest::currentTestFailed())
            return;
        ui::ValidationPage page;
        page.resize(1400, 800);
        page.show();
        QVERIFY(QTest::qWaitForWindowExposed(&page));
        QString error;
        QVERIFY2(page.loadResults(dir.path(), &error), qPrintable(error));
        QCOMPARE(page.runNames(), (QStringList{QStringLiteral("simultaneous"), QStringLiteral("scurve")}));

        // Per run: 3 joints × 3 figures, 2 steps, the tip.
        QTableView *t = page.resultTable();
        const sc::ui::ValidationResultModel *m = page.results();
        QCOMPARE(t->model()->rowCount(), 2 * (9 + 2 + 1));
        int r = m->find(QStringLiteral("scurve"), QStringLiteral("q2"), QStringLiteral("position max"));
        QVERIFY(r >= 0);
        QCOMPARE(cell(t, r, 3), QStringLiteral("1.02 mm"));
        QCOMPARE(cell(t, r, 4), QStringLiteral("0.5 mm"));
        QCOMPARE(cell(t, r, 5), QStringLiteral("FAIL"));
        r = m->find(QStringLiteral("simultaneous"), QStringLiteral("q1"), QStringLiteral("acceleration rms"));
        QVERIFY(r >= 0);
        QCOMPARE(cell(t, r, 3), QStringLiteral("2.7 deg/s²"));
        QCOMPARE(cell(t, r, 5), QStringLiteral("PASS"));
        r = m->find(QStringLiteral("scurve"), QStringLiteral("step 1 (q1+q2)"), QStringLiteral("duration"));
        QVERIFY(r >= 0);
        QCOMPARE(cell(t, r, 3), QStringLiteral("never settled"));
        QCOMPARE(cell(t, r, 5), QStringLiteral("FAIL"));
        r = m->find(QStringLiteral("scurve"), QStringLiteral("tip"), QStringLiteral("distance to B"));
        QVERIFY(r >= 0);
        QCOMPARE(cell(t, r, 3), QStringLiteral("0.903 mm"));

        // The first run's plot is shown, the selector switches to the other one.
        QCOMPARE(page.plotSelector()->count(), 2);
        QCOMPARE(page.plotView()->image().size(), QSize(1800, 1200));
        page.plotSelector()->setCurrentIndex(1);
        QCOMPARE(page.plotView()->image().size(), QSize(1200, 900));
        page.selectRun(0);
        QCOMPARE(page.plotSelector()->currentIndex(), 0);
        QCOMPARE(page.plotView()->image().size(), QSize(1800, 1200));

        // The plot is drawn scaled into the view: the view's pixels are not all background.
        const QImage view = page.plotView()->grab().toImage();
        QVERIFY(view.width() < 1800);
        int white = 0;
        for (int y = 0; y < view.height(); y += 4)
            for (int x = 0; x < view.width(); x += 4)
                if (qGray(view.pixel(x, y)) > 240)
                    ++white;
        QVERIFY2(white > 100, "the plot's white background is not on screen");

        page.appendLog(QStringLiteral("validation: scurve run (jerk-limited S-curve (PROFILE 1)), planned 4.890 s"));
        page.appendLog(QStringLiteral("validation: FAIL scurve: q2 position max 1.02 mm > 0.5 mm"), true);
        page.showFinished(1, QStringLiteral("at least one figure outside its tolerance"), dir.path());
        QVERIFY2(page.statusLabel()->text().startsWith(QStringLiteral("FAIL — at least one figure")), qPrintable(page.statusLabel()->text()));
        QVERIFY2(page.statusLabel()->text().contains(QStringLiteral("1 failed figure(s), failing joints: q2")),
                 qPrintable(page.statusLabel()->text()));
        QCOMPARE(page.resultTable()->model()->rowCount(), 24); // reloaded by showFinished, not appended
        QVERIFY(page.directoryLabel()->text().contains(QDir::toNativeSeparators(dir.path())));
        const QString shot = QStringLiteral(SURGEON_TEST_ARTIFACTS "/technician_validation.png");
        QVERIFY(page.grab().save(shot));
        QVERIFY(QFile::exists(shot));
    }

    void runControls()
    {
        ui::ValidationPage page;
        QSignalSpy run(&page, &ui::ValidationPage::runRequested);
        QSignalSpy abort(&page, &ui::ValidationPage::abortRequested);
        QVERIFY(!page.abortButton()->isEnabled());
        page.modeSelector()->setCurrentIndex(page.modeSelector()->findData(QStringLiteral("sequential")));
        page.scurveCheck()->setChecked(true);
        page.runButton()->click();
        QCOMPARE(run.size(), 1);
        QCOMPARE(run.at(0).at(0).toString(), QStringLiteral("sequential"));
        QCOMPARE(run.at(0).at(1).toBool(), true);

        page.showStarted(QStringLiteral("/data/validation/validation-20250101-120000"));
        QVERIFY(page.isRunning());
        QVERIFY(!page.runButton()->isEnabled());
        QVERIFY(!page.modeSelector()->isEnabled());
        QVERIFY(page.abortButton()->isEnabled());
        QVERIFY(page.directoryLabel()->text().contains(QStringLiteral("validation-20250101-120000")));
        page.appendLog(QStringLiteral("validation: homing"));
        page.appendLog(QStringLiteral("validation: FAIL x"), true);
        QVERIFY(page.logView()->toPlainText().contains(QStringLiteral("validation: homing\nvalidation: FAIL x")));
        page.abortButton()->click();
        QCOMPARE(abort.size(), 1);

        // An error run without outputs: the message is shown, Run is available again.
        QTemporaryDir empty;
        page.showFinished(2, QStringLiteral("no connection to the PLC at 127.0.0.1:1502 within 10 s"), empty.path());
        QVERIFY(!page.isRunning());
        QVERIFY(page.runButton()->isEnabled());
        QVERIFY(page.statusLabel()->text().contains(QStringLiteral("ERROR — no connection to the PLC")));
        QCOMPARE(page.resultTable()->model()->rowCount(), 0);

        page.showRefused(QStringLiteral("disable the drives first (state enabled)"));
        QVERIFY(page.statusLabel()->text().contains(QStringLiteral("disable the drives first")));
    }

    void refusesBadFolders()
    {
        ui::ValidationPage page;
        QTemporaryDir dir;
        QString error;
        QVERIFY(!page.loadResults(dir.path(), &error));
        QVERIFY2(error.contains(QStringLiteral("summary.json")), qPrintable(error));

        QFile f(dir.filePath(QStringLiteral("summary.json")));
        QVERIFY(f.open(QIODevice::WriteOnly));
        f.write("{ not json");
        f.close();
        QVERIFY(!page.loadResults(dir.path(), &error));
        QVERIFY2(error.contains(QStringLiteral("not JSON")), qPrintable(error));

        QVERIFY(f.open(QIODevice::WriteOnly | QIODevice::Truncate));
        f.write(R"({"events": []})");
        f.close();
        QVERIFY(!page.loadResults(dir.path(), &error));
        QVERIFY2(error.contains(QStringLiteral("not a validation summary")), qPrintable(error));
        QCOMPARE(page.resultTable()->model()->rowCount(), 0);
        QCOMPARE(page.plotSelector()->count(), 0);

        // A summary whose PNG is missing: the table loads, the plot says what is missing.
        QVERIFY(f.open(QIODevice::WriteOnly | QIODevice::Truncate));
        f.write(R"({"pass": true, "runs": [{"name": "sequential", "pass": true, "joints": [], "steps": []}]})");
        f.close();
        QVERIFY(page.loadResults(dir.path(), &error));
        QCOMPARE(page.plotSelector()->itemText(0), QStringLiteral("sequential (no plot)"));
        QVERIFY(page.plotView()->image().isNull());
    }
};

QTEST_MAIN(TestValidationPage)
#include "tst_validation_page.moc"
