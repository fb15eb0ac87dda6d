// The technician screen offscreen: PIN gating with an injected clock, calibration validation and
// atomic save, homing masks, diagnostics registers, bounded plots, and a PNG of every page.
#include "sc/drivers/config.h"
#include "sc/drivers/control_loop.h"
#include "sc/drivers/event_log.h"
#include "sc/ui/joint_plot.h"
#include "sc/ui/main_window.h"
#include "sc/drivers/technician_access.h"
#include "sc/ui/technician/calibration_page.h"
#include "sc/ui/technician/pin_pages.h"
#include "sc/ui/technician_panel.h"
#include "sc/ui/technician/homing_page.h"
#include "sc/ui/technician/diagnostics_page.h"
#include "sc/ui/technician/event_log_page.h"
#include "sc/ui/page_navigator.h"

#include <QAbstractSpinBox>
#include <QApplication>
#include <QComboBox>
#include <QCryptographicHash>
#include <QDoubleSpinBox>
#include <QFile>
#include <QFileInfo>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QSignalSpy>
#include <QTableView>
#include <QTableWidget>
#include <QTemporaryDir>
#include <QTest>

#include <chrono>

using namespace std::chrono_literals;
using sc::drivers::TechnicianAccess;
using sc::ui::TechnicianPanel;

namespace {

const QString kPin = QStringLiteral("135790");

sc::drivers::TechnicianSettings settings()
{
    sc::drivers::TechnicianSettings s;
    s.pinHash = *sc::drivers::hashPin(kPin, sc::drivers::PinCost::cheapest());
    s.maxAttempts = 3;
    s.lockoutS = 60;
    return s;
}

/// Types \a pin and Enter, and waits for the check (a worker thread) to report.
void typePin(TechnicianPanel &panel, const QString &pin)
{
    panel.pinPage()->edit()->setFocus();
    QTest::keyClicks(panel.pinPage()->edit(), pin);
    QTest::keyClick(panel.pinPage()->edit(), Qt::Key_Return);
    QTRY_VERIFY_WITH_TIMEOUT(!panel.pinCheckPending(), 10000);
}

QString artifact(const char *name) { return QStringLiteral(SURGEON_TEST_ARTIFACTS "/") + QLatin1String(name); }

} // namespace

class TestTechnician : public QObject {
    Q_OBJECT
private slots:
    void initTestCase()
    {
        qApp->setStyleSheet(sc::ui::consoleStyleSheet());
        qRegisterMetaType<sc::drivers::Config>();
    }

    void pinGatingOnTheScreen()
    {
        sc::drivers::EventLog log;
        TechnicianPanel panel(&log);
        auto now = TechnicianAccess::Clock::time_point{} + 5000s;
        panel.setClock([&now] { return now; });
        panel.setAuth(settings());
        panel.resize(1200, 760);
        panel.show();
        QVERIFY(QTest::qWaitForWindowExposed(&panel));
        QVERIFY(!panel.isUnlocked());
        QVERIFY(panel.pinPage()->isVisible());
        QVERIFY(!panel.pages()->isVisible());

        // Only digits are accepted by the field.
        QTest::keyClicks(panel.pinPage()->edit(), QStringLiteral("12ab"));
        QCOMPARE(panel.pinPage()->edit()->text(), QStringLiteral("12"));
        panel.pinPage()->edit()->clear();

        typePin(panel, QStringLiteral("135791"));
        QVERIFY(!panel.isUnlocked());
        QVERIFY2(panel.pinPage()->message()->text().contains(QStringLiteral("2 attempts left")), qPrintable(panel.pinPage()->message()->text()));
        QVERIFY(panel.pinPage()->edit()->text().isEmpty());
        QVERIFY(panel.grab().save(artifact("technician_pin.png")));
        typePin(panel, QStringLiteral("135792"));
        QVERIFY(panel.pinPage()->message()->text().contains(QStringLiteral("1 attempt left")));
        typePin(panel, QStringLiteral("135793"));
        QVERIFY2(panel.pinPage()->message()->text().contains(QStringLiteral("locked for 60")), qPrintable(panel.pinPage()->message()->text()));

        now += 30s;
        typePin(panel, kPin);
        QVERIFY(!panel.isUnlocked());
        QVERIFY2(panel.pinPage()->message()->text().contains(QStringLiteral("locked for 30")), qPrintable(panel.pinPage()->message()->text()));

        now += 31s;
        QSignalSpy unlocked(&panel, &TechnicianPanel::unlockedChanged);
        typePin(panel, kPin);
        QVERIFY(panel.isUnlocked());
        QCOMPARE(unlocked.count(), 1);
        QVERIFY(panel.pages()->isVisible());

        // Logout button (keyboard mnemonic Alt+O) locks again.
        QTest::mouseClick(panel.logoutButton(), Qt::LeftButton);
        QVERIFY(!panel.isUnlocked());
        QVERIFY(panel.pinPage()->isVisible());

        // Hiding the screen (leaving it) locks again.
        typePin(panel, kPin);
        QVERIFY(panel.isUnlocked());
        panel.hide();
        QVERIFY(!panel.isUnlocked());
        panel.show();
        QVERIFY(panel.pinPage()->isVisible());

        // Logins, lock-out and logouts are in the event log.
        int operatorEvents = 0;
        for (const auto &e : log.recent())
            operatorEvents += e.kind == sc::drivers::EventKind::Operator && e.source == QStringLiteral("technician");
        QVERIFY(operatorEvents >= 5);
    }

    void lockOutSurvivesANewScreen()
    {
        // The count and the lock-out are in the state file: a new panel (a restarted console)
        // with the same file is still locked, and a good entry after it clears the file.
        QTemporaryDir dir;
        const QString state = dir.filePath(QStringLiteral("technician-access.json"));
        auto now = TechnicianAccess::Clock::time_point{} + 9000s;
        {
            TechnicianPanel panel(nullptr);
            panel.setClock([&now] { return now; });
            panel.setAuth(settings(), state);
            typePin(panel, QStringLiteral("111111"));
            typePin(panel, QStringLiteral("111112"));
        }
        {
            TechnicianPanel panel(nullptr);
            panel.setClock([&now] { return now; });
            panel.setAuth(settings(), state);
            typePin(panel, QStringLiteral("111113")); // the third wrong entry, across the restart
            QVERIFY2(panel.pinPage()->message()->text().contains(QStringLiteral("locked for 60")), qPrintable(panel.pinPage()->message()->text()));
        }
        TechnicianPanel panel(nullptr);
        panel.setClock([&now] { return now; });
        now += 10s;
        panel.setAuth(settings(), state);
        typePin(panel, kPin);
        QVERIFY(!panel.isUnlocked());
        QVERIFY2(panel.pinPage()->message()->text().contains(QStringLiteral("locked for 50")), qPrintable(panel.pinPage()->message()->text()));
        now += 50s;
        typePin(panel, kPin);
        QVERIFY(panel.isUnlocked());
        QCOMPARE(QFileInfo(state).permissions() & (QFileDevice::ReadGroup | QFileDevice::ReadOther), QFileDevice::Permissions{});
    }

    void changePinOnTheScreen()
    {
        QTemporaryDir dir;
        const QString path = dir.filePath(QStringLiteral("config.json"));
        sc::drivers::Config config = sc::drivers::ConfigStore::defaults();
        config.technician = settings();
        QVERIFY(!sc::drivers::ConfigStore::save(path, config));
        sc::drivers::EventLog log;
        TechnicianPanel panel(&log);
        panel.setPinCost(sc::drivers::PinCost::cheapest());
        panel.setConfig(config, path);
        panel.setAuth(config.technician);
        panel.resize(1200, 760);
        panel.show();
        QVERIFY(QTest::qWaitForWindowExposed(&panel));
        typePin(panel, kPin);
        QVERIFY(panel.isUnlocked());
        QSignalSpy finished(&panel, &TechnicianPanel::pinChangeFinished);
        auto change = [&](const QString &old, const QString &next, const QString &again) {
            QTest::mouseClick(panel.changePinButton(), Qt::LeftButton);
            QVERIFY(panel.changePinPage()->isVisible());
            panel.changePinPage()->edit(0)->setText(old);
            panel.changePinPage()->edit(1)->setText(next);
            panel.changePinPage()->edit(2)->setText(again);
            QTest::mouseClick(panel.changePinPage()->okButton(), Qt::LeftButton);
            QTRY_VERIFY_WITH_TIMEOUT(!panel.pinCheckPending(), 10000);
        };
        // Refused, each for its reason, and nothing written.
        const QByteArray before = [&] { QFile f(path); f.open(QIODevice::ReadOnly); return f.readAll(); }();
        struct Case { QString old, next, again, reason; };
        const Case refused[] = {
            {kPin, QStringLiteral("24681"), QStringLiteral("24681"), QStringLiteral("at least 6 digits")},
            {kPin, QStringLiteral("975310"), QStringLiteral("975311"), QStringLiteral("differ")},
            {kPin, sc::drivers::PinPolicy::defaultPin(), sc::drivers::PinPolicy::defaultPin(), QStringLiteral("default PIN")},
            {kPin, kPin, kPin, QStringLiteral("current one")},
            {QStringLiteral("000000"), QStringLiteral("975310"), QStringLiteral("975310"), QStringLiteral("current PIN is wrong")},
        };
        for (const Case &c : refused) {
            change(c.old, c.next, c.again);
            QVERIFY2(panel.changePinPage()->message()->text().contains(c.reason), qPrintable(panel.changePinPage()->message()->text()));
            QCOMPARE(finished.takeLast().at(0).toBool(), false);
        }
        QFile f(path);
        QVERIFY(f.open(QIODevice::ReadOnly));
        QCOMPARE(f.readAll(), before);
        f.close();
        QVERIFY(panel.grab().save(artifact("technician_change_pin.png")));

        change(kPin, QStringLiteral("975310"), QStringLiteral("975310"));
        QCOMPARE(finished.takeLast().at(0).toBool(), true);
        QVERIFY(panel.pages()->isVisible());
        // Saved: the file now verifies the new PIN only, is owner-only, and no PIN is in it or in the log.
        auto reloaded = sc::drivers::ConfigStore::load(path);
        QVERIFY(std::holds_alternative<sc::drivers::Config>(reloaded));
        const auto &saved = std::get<sc::drivers::Config>(reloaded);
        QVERIFY(sc::drivers::verifyPin(saved.technician.pinHash, QStringLiteral("975310")));
        QVERIFY(!sc::drivers::verifyPin(saved.technician.pinHash, kPin));
        QCOMPARE(saved.revision, config.revision + 1);
        QCOMPARE(QFileInfo(path).permissions() & ~(QFileDevice::ReadOwner | QFileDevice::WriteOwner | QFileDevice::ReadUser | QFileDevice::WriteUser),
                 QFileDevice::Permissions{});
        QVERIFY(f.open(QIODevice::ReadOnly));
        QVERIFY(!f.readAll().contains("975310"));
        bool changedLogged = false;
        for (const auto &e : log.recent()) {
            QVERIFY(!e.toJsonLine().contains("975310"));
            QVERIFY(!e.toJsonLine().contains(kPin.toLatin1()));
            changedLogged |= e.message == QStringLiteral("technician PIN changed");
        }
        QVERIFY(changedLogged);
        panel.logout();
        typePin(panel, kPin);
        QVERIFY(!panel.isUnlocked());
        typePin(panel, QStringLiteral("975310"));
        QVERIFY(panel.isUnlocked());
    }

    void calibrationRefusesAndSaves_data()
    {
        QTest::addColumn<QString>("key");
        QTest::addColumn<double>("value");
        QTest::newRow("soft max below soft min") << QStringLiteral("robot.joints.q2.soft_max_mm") << 1.0;
        QTest::newRow("zero velocity") << QStringLiteral("robot.joints.q3.max_velocity_mm_s") << 0.0;
        QTest::newRow("soft min outside travel") << QStringLiteral("robot.joints.q1.soft_min_deg") << -200.0;
        QTest::newRow("watchdog too short") << QStringLiteral("plc.watchdog_ms") << 20.0;
    }

    void calibrationRefusesAndSaves()
    {
        QFETCH(QString, key);
        QFETCH(double, value);
        QTemporaryDir dir;
        QVERIFY(dir.isValid());
        const QString path = dir.filePath(QStringLiteral("console.json"));
        sc::drivers::Config config = sc::drivers::ConfigStore::defaults();
        QVERIFY(!sc::drivers::ConfigStore::save(path, config));
        QFile::remove(path + QStringLiteral(".prev"));
        QFile f(path);
        QVERIFY(f.open(QIODevice::ReadOnly));
        const QByteArray before = f.readAll();
        f.close();

        sc::drivers::EventLog log;
        TechnicianPanel panel(&log);
        panel.setAuth(settings());
        panel.setConfig(config, path);
        panel.resize(1200, 760);
        panel.show();
        QVERIFY(QTest::qWaitForWindowExposed(&panel));
        typePin(panel, kPin);
        panel.pages()->setCurrentWidget(panel.calibrationPage());
        QSignalSpy saved(&panel, &TechnicianPanel::configSaved);
        QSignalSpy apply(&panel, &TechnicianPanel::applyToPlcRequested);

        QDoubleSpinBox *field = panel.calibrationPage()->field(key);
        QVERIFY2(field, qPrintable(key));
        field->setValue(value);
        QVERIFY(field->property("invalid").toBool());
        QVERIFY2(panel.calibrationPage()->message()->text().contains(key), qPrintable(panel.calibrationPage()->message()->text()));
        QTest::mouseClick(panel.calibrationPage()->saveButton(), Qt::LeftButton);
        QTest::mouseClick(panel.calibrationPage()->applyButton(), Qt::LeftButton);
        QCOMPARE(saved.count(), 0);
        QCOMPARE(apply.count(), 0);
        QVERIFY(panel.calibrationPage()->message()->text().contains(key));
        QVERIFY(f.open(QIODevice::ReadOnly));
        QCOMPARE(f.readAll(), before); // nothing written
        f.close();
        QVERIFY(!QFile::exists(path + QStringLiteral(".prev")));
        if (QTest::currentDataTag() == QLatin1String("soft max below soft min"))
            QVERIFY(panel.grab().save(artifact("technician_calibration_refused.png")));

        // A valid value: saved atomically with revision + 1 and sent to the PLC.
        QDoubleSpinBox *softMax = panel.calibrationPage()->field(QStringLiteral("robot.joints.q2.soft_max_mm"));
        QDoubleSpinBox *velocity = panel.calibrationPage()->field(QStringLiteral("robot.joints.q3.max_velocity_mm_s"));
        QDoubleSpinBox *softMin = panel.calibrationPage()->field(QStringLiteral("robot.joints.q1.soft_min_deg"));
        QDoubleSpinBox *watchdog = panel.calibrationPage()->field(QStringLiteral("plc.watchdog_ms"));
        QCOMPARE(watchdog->decimals(), 0); // an integer key
        softMax->setValue(460.5);
        velocity->setValue(25.0);
        softMin->setValue(-170.0);
        watchdog->setValue(250);
        QVERIFY2(!field->property("invalid").toBool(), qPrintable(panel.calibrationPage()->message()->text()));
        QTest::mouseClick(panel.calibrationPage()->saveButton(), Qt::LeftButton);
        QCOMPARE(saved.count(), 1);
        auto loaded = sc::drivers::ConfigStore::load(path);
        if (auto *err = std::get_if<sc::drivers::ConfigError>(&loaded))
            QFAIL(qPrintable(err->message()));
        const auto &c = std::get<sc::drivers::Config>(loaded);
        QCOMPARE(c.revision, config.revision + 1);
        QVERIFY(std::abs(c.robot.joints[1].softMax - 0.4605) < 1e-9);
        QVERIFY(std::abs(c.robot.joints[2].maxVelocity - 0.025) < 1e-9);
        QCOMPARE(c.plc.watchdogMs, 250);
        // Untouched values are kept exactly.
        QCOMPARE(c.robot.joints[1].travelMax, config.robot.joints[1].travelMax);
        QCOMPARE(c.robot.joints[0].maxJerk, config.robot.joints[0].maxJerk);
        QVERIFY(QFile::exists(path + QStringLiteral(".prev")));
        QCOMPARE(panel.config().revision, config.revision + 1);
        bool configEvent = false;
        for (const auto &e : log.recent())
            configEvent |= e.kind == sc::drivers::EventKind::Config && e.data.value(QStringLiteral("revision")).toInt() == c.revision;
        QVERIFY(configEvent);

        QTest::mouseClick(panel.calibrationPage()->applyButton(), Qt::LeftButton);
        QCOMPARE(apply.count(), 1);
        const auto sent = apply.at(0).at(0).value<sc::drivers::Config>();
        QVERIFY(std::abs(sent.robot.joints[1].softMax - 0.4605) < 1e-9);
        QCOMPARE(sent.plc.watchdogMs, 250);
        panel.calibrationPage()->showApplyResult(false, QStringLiteral("read-back differs at SOFT_MAX_Q2"));
        QVERIFY(panel.calibrationPage()->message()->text().contains(QStringLiteral("NOT applied")));
        panel.calibrationPage()->showApplyResult(true, QStringLiteral("58 registers"));
        QVERIFY(panel.calibrationPage()->message()->text().contains(QStringLiteral("read back")));
        if (QTest::currentDataTag() == QLatin1String("zero velocity"))
            QVERIFY(panel.grab().save(artifact("technician_calibration.png")));
    }

    void homingButtonsAndLamps()
    {
        TechnicianPanel panel(nullptr);
        panel.setAuth(settings());
        panel.resize(1200, 760);
        panel.show();
        QVERIFY(QTest::qWaitForWindowExposed(&panel));
        typePin(panel, kPin);
        QVERIFY(panel.isUnlocked());
        panel.pages()->setCurrentWidget(panel.homingPage());

        sc::drivers::ControlSnapshot s;
        s.state = sc::core::SystemState::Connected;
        panel.updateSnapshot(s);
        panel.refreshVisiblePage();
        QVERIFY(!panel.homingPage()->homeAllButton()->isEnabled()); // drives off: no homing

        s.state = sc::core::SystemState::Enabled;
        s.limitSwitches = 0b100001; // q1−, q3+
        s.homeSensors = 0b010;
        panel.updateSnapshot(s);
        panel.refreshVisiblePage();
        QVERIFY(panel.homingPage()->homeAllButton()->isEnabled());
        QCOMPARE(panel.homingPage()->limitLamp(0)->property("lampState").toString(), QStringLiteral("red"));
        QCOMPARE(panel.homingPage()->limitLamp(1)->property("lampState").toString(), QStringLiteral("off"));
        QCOMPARE(panel.homingPage()->limitLamp(5)->property("lampState").toString(), QStringLiteral("red"));
        QCOMPARE(panel.homingPage()->homeSensorLamp(1)->property("lampState").toString(), QStringLiteral("amber"));
        QCOMPARE(panel.homingPage()->homeSensorLamp(0)->property("lampState").toString(), QStringLiteral("off"));

        QSignalSpy spy(&panel, &TechnicianPanel::homeRequested);
        for (int axis = 0; axis < 3; ++axis)
            QTest::mouseClick(panel.homingPage()->homeButton(axis), Qt::LeftButton);
        QTest::mouseClick(panel.homingPage()->homeAllButton(), Qt::LeftButton);
        QCOMPARE(spy.count(), 4);
        QCOMPARE(spy.at(0).at(0).value<quint8>(), quint8(0x1));
        QCOMPARE(spy.at(1).at(0).value<quint8>(), quint8(0x2));
        QCOMPARE(spy.at(2).at(0).value<quint8>(), quint8(0x4));
        QCOMPARE(spy.at(3).at(0).value<quint8>(), quint8(0xF));

        // A homing run: busy, then homed.
        s.state = sc::core::SystemState::Homing;
        s.busyMask = 0x7;
        s.homedMask = 0x1;
        panel.updateSnapshot(s);
        panel.refreshVisiblePage();
        QVERIFY(panel.homingPage()->progress()->text().contains(QStringLiteral("in progress")));
        QCOMPARE(panel.homingPage()->busyLamp(2)->property("lampState").toString(), QStringLiteral("amber"));
        QCOMPARE(panel.homingPage()->homedLamp(0)->property("lampState").toString(), QStringLiteral("green"));
        QVERIFY(panel.grab().save(artifact("technician_homing.png")));
        s.state = sc::core::SystemState::Ready;
        s.busyMask = 0;
        s.homedMask = 0x7;
        panel.updateSnapshot(s);
        QVERIFY2(panel.homingPage()->result()->text().startsWith(QStringLiteral("Homed")), qPrintable(panel.homingPage()->result()->text()));

        // A failed run names the fault.
        QTest::mouseClick(panel.homingPage()->homeButton(1), Qt::LeftButton);
        s.state = sc::core::SystemState::Homing;
        panel.updateSnapshot(s);
        s.state = sc::core::SystemState::Fault;
        s.faultText = QStringLiteral("hard limit switch q2+");
        panel.updateSnapshot(s);
        QVERIFY(panel.homingPage()->result()->text().contains(QStringLiteral("FAILED")));
        QVERIFY(panel.homingPage()->result()->text().contains(QStringLiteral("hard limit switch q2+")));
    }

    void diagnosticsShowsRegisters()
    {
        TechnicianPanel panel(nullptr);
        panel.setAuth(settings());
        panel.resize(1200, 760);
        panel.show();
        QVERIFY(QTest::qWaitForWindowExposed(&panel));
        typePin(panel, kPin);
        panel.pages()->setCurrentWidget(panel.diagnosticsPage());
        sc::drivers::ControlSnapshot s;
        for (int a = 0; a < 44; ++a)
            s.plcRegisters[static_cast<std::size_t>(a)] = static_cast<std::uint16_t>(a * 1000 + 7);
        s.plcRegisters[0] = 0x020B;
        s.plc = {sc::drivers::LinkHealth::Up, QString(), 1.8, 9.0};
        s.pico = {sc::drivers::LinkHealth::Lost, QStringLiteral("no answer for 300 ms"), 0.0, 300.0};
        s.periodP50Us = 10001;
        s.periodP99Us = 10420;
        s.picoFlags = 0x5;
        s.wristCurrentMa = {120, 80, 95, 40};
        panel.updateSnapshot(s);
        QTableWidget *t = panel.diagnosticsPage()->registerTable();
        QCOMPARE(t->rowCount(), 44);
        QTRY_COMPARE(t->item(0, 2)->text(), QStringLiteral("0x020B"));
        QCOMPARE(t->item(0, 1)->text(), QStringLiteral("STATUS"));
        QCOMPARE(t->item(0, 3)->text(), QStringLiteral("523"));
        QCOMPARE(t->item(43, 1)->text(), QStringLiteral("CMD_RESULT"));
        QCOMPARE(t->item(43, 3)->text(), QStringLiteral("43007"));
        QCOMPARE(t->item(12, 1)->text(), QStringLiteral("ACTUAL_POS_Q2 (high)"));
        QCOMPARE(t->item(12, 3)->text(), QString::number(12007));
        QCOMPARE(t->item(35, 1)->text(), QStringLiteral("SETPOINT_ACC_Q1 (low)"));
        QCOMPARE(t->item(40, 1)->text(), QStringLiteral("PLC_CYCLE_US"));
        QVERIFY(panel.diagnosticsPage()->loopLabel()->text().contains(QStringLiteral("10420")));
        QVERIFY(panel.diagnosticsPage()->telemetryLabel()->text().contains(QStringLiteral("120 / 80 / 95 / 40")));
        QVERIFY(panel.grab().save(artifact("technician_diagnostics.png")));
    }

    void plotsAreBounded()
    {
        TechnicianPanel panel(nullptr);
        panel.setAuth(settings());
        panel.resize(1200, 760);
        panel.show();
        QVERIFY(QTest::qWaitForWindowExposed(&panel));
        typePin(panel, kPin);
        sc::ui::JointPlot *plot = panel.plotsPage();
        const auto t0 = std::chrono::steady_clock::now();
        // 1000 snapshots at 100 Hz (10 s) while the plot is hidden: buffered, not drawn.
        for (int i = 0; i < 1000; ++i) {
            sc::drivers::ControlSnapshot s;
            s.time = t0 + std::chrono::milliseconds(10 * i);
            const double t = 0.01 * i;
            s.setpointQ = {0.5 * std::sin(t), 0.1 + 0.05 * std::sin(t), 0.05 * t / 10.0};
            s.setpointQd = {0.5 * std::cos(t), 0.05 * std::cos(t), 0.005};
            s.setpointQdd = {-0.5 * std::sin(t), -0.05 * std::sin(t), 0.0};
            s.measuredQ = s.setpointQ * 0.98;
            s.measuredQd = s.setpointQd * 0.98;
            panel.updateSnapshot(s);
        }
        QCOMPARE(plot->pointCount(), 0); // hidden: nothing drawn
        QVERIFY(plot->sampleCount() <= plot->capacity());
        QVERIFY2(plot->sampleCount() >= 200 && plot->sampleCount() <= 310, qPrintable(QString::number(plot->sampleCount())));
        panel.pages()->setCurrentWidget(panel.plotsPage());
        QTRY_VERIFY(plot->pointCount() > 0);
        QVERIFY(plot->pointCount() <= 6 * plot->capacity());
        // 5000 more: the buffer does not grow.
        for (int i = 1000; i < 6000; ++i) {
            sc::drivers::ControlSnapshot s;
            s.time = t0 + std::chrono::milliseconds(10 * i);
            panel.updateSnapshot(s);
        }
        QVERIFY(plot->sampleCount() <= plot->capacity());
        QVERIFY(plot->capacity() <= 310);
        plot->setJoint(1);
        plot->refresh();
        QVERIFY(plot->pointCount() <= 6 * plot->capacity());
        plot->setJoint(0);
        for (int i = 6000; i < 7000; ++i) {
            sc::drivers::ControlSnapshot s;
            s.time = t0 + std::chrono::milliseconds(10 * i);
            const double t = 0.01 * i;
            s.setpointQ = {0.5 * std::sin(t), 0.1 + 0.05 * std::sin(t), 0.0};
            s.setpointQd = {0.5 * std::cos(t), 0.05 * std::cos(t), 0.0};
            s.setpointQdd = {-0.5 * std::sin(t), -0.05 * std::sin(t), 0.0};
            s.measuredQ = {0.5 * std::sin(t - 0.05), 0.1 + 0.05 * std::sin(t - 0.05), 0.0};
            s.measuredQd = {0.5 * std::cos(t - 0.05), 0.05 * std::cos(t - 0.05), 0.0};
            panel.updateSnapshot(s);
        }
        plot->refresh();
        QVERIFY(plot->pointCount() <= 6 * plot->capacity());
        QVERIFY(panel.grab().save(artifact("technician_plots.png")));
    }

    void plotDerivativesNeedHistory()
    {
        // q1 turns at 0.5 rad/s, stops during a 2 s gap in the samples (a hidden window, a
        // stalled loop), then turns the other way. The acceleration is differentiated only
        // between close samples: no −14 rad/s² artifact across the gap, and the axis scales to
        // the real data (0), not to it.
        sc::ui::JointPlot plot(nullptr, 10.0, 30.0);
        plot.resize(600, 500);
        plot.show();
        QVERIFY(QTest::qWaitForWindowExposed(&plot));
        const auto t0 = std::chrono::steady_clock::now();
        auto sample = [&](int ms, double qd) {
            sc::drivers::ControlSnapshot s;
            s.time = t0 + std::chrono::milliseconds(ms);
            s.measuredQd = {qd, 0.0, 0.0};
            s.setpointQd = s.measuredQd;
            plot.append(s);
        };
        for (int ms = 0; ms <= 2000; ms += 40)
            sample(ms, 0.5);
        for (int ms = 4000; ms <= 6000; ms += 40)
            sample(ms, -0.5);
        plot.refresh();
        const auto [lo, hi] = plot.yRange(2);
        QVERIFY2(lo >= -1.0 && hi <= 1.0, qPrintable(QStringLiteral("acceleration axis %1..%2 °/s²").arg(lo).arg(hi)));
        const auto [vlo, vhi] = plot.yRange(1);
        QVERIFY(vlo < -28.0 && vhi > 28.0); // ±0.5 rad/s = ±28.6 °/s is drawn
    }

    void eventLogModelKeepsTheNewest()
    {
        // Bounded: the oldest events go, the newest stay, and the filter follows.
        sc::ui::EventLogModel model(3);
        sc::ui::EventFilterProxy proxy;
        proxy.setSourceModel(&model);
        proxy.setKind(static_cast<int>(sc::drivers::EventKind::Fault));
        for (int i = 0; i < 5; ++i) {
            sc::drivers::Event e;
            e.kind = i % 2 ? sc::drivers::EventKind::Fault : sc::drivers::EventKind::Info;
            e.source = QStringLiteral("src%1").arg(i);
            e.message = QStringLiteral("event %1").arg(i);
            model.append(e);
        }
        QCOMPARE(model.rowCount(), 3);
        QCOMPARE(model.event(0).message, QStringLiteral("event 2"));
        QCOMPARE(model.event(2).message, QStringLiteral("event 4"));
        QCOMPARE(proxy.rowCount(), 1); // event 3; event 1 fell out
        QCOMPARE(proxy.index(0, sc::ui::EventLogModel::MessageColumn).data().toString(), QStringLiteral("event 3"));
        QCOMPARE(model.origins().size(), 5);
    }

    void eventLogFilters()
    {
        sc::drivers::EventLog log;
        log.log(sc::drivers::EventKind::Transition, QStringLiteral("supervisor"), QStringLiteral("Connected -> Enabled"));
        log.log(sc::drivers::EventKind::Fault, QStringLiteral("plc"), QStringLiteral("following error on q2"));
        TechnicianPanel panel(&log);
        panel.setAuth(settings());
        panel.resize(1200, 760);
        panel.show();
        QVERIFY(QTest::qWaitForWindowExposed(&panel));
        typePin(panel, kPin);
        panel.pages()->setCurrentWidget(panel.logPage());
        log.log(sc::drivers::EventKind::Link, QStringLiteral("pico"), QStringLiteral("Pico link lost"));
        sc::ui::EventLogPage *page = panel.logPage();
        QTableView *view = page->view();
        auto visible = [view] { return view->model()->rowCount(); };
        QTRY_VERIFY(page->model()->rowCount() >= 4); // 2 before, the login, 1 live
        const int all = visible();
        QCOMPARE(all, page->model()->rowCount());
        // By kind: the one fault.
        page->kindFilter()->setCurrentIndex(page->kindFilter()->findData(static_cast<int>(sc::drivers::EventKind::Fault)));
        QCOMPARE(visible(), 1);
        QCOMPARE(view->model()->index(0, sc::ui::EventLogModel::MessageColumn).data().toString(), QStringLiteral("following error on q2"));
        page->kindFilter()->setCurrentIndex(0);
        QCOMPARE(visible(), all);
        // By origin: every origin seen is offered, "pico" shows only the Pico's line.
        QTRY_VERIFY(page->originFilter()->findData(QStringLiteral("pico")) > 0);
        QVERIFY(page->originFilter()->findData(QStringLiteral("supervisor")) > 0);
        page->originFilter()->setCurrentIndex(page->originFilter()->findData(QStringLiteral("pico")));
        QCOMPARE(visible(), 1);
        QCOMPARE(view->model()->index(0, sc::ui::EventLogModel::OriginColumn).data().toString(), QStringLiteral("pico"));
        page->originFilter()->setCurrentIndex(0);
        // By text, in origin or message, case-insensitive; combined with the kind.
        QTest::keyClicks(page->textFilter(), QStringLiteral("Q2"));
        QCOMPARE(visible(), 1);
        page->kindFilter()->setCurrentIndex(page->kindFilter()->findData(static_cast<int>(sc::drivers::EventKind::Link)));
        QCOMPARE(visible(), 0);
        page->kindFilter()->setCurrentIndex(0);
        page->textFilter()->clear();
        QCOMPARE(visible(), all);
        QVERIFY(panel.grab().save(artifact("technician_log.png")));
    }
};

QTEST_MAIN(TestTechnician)
#include "tst_technician.moc"
