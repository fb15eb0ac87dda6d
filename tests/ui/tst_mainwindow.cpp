// The main window starts offscreen and shows its three areas and the E-stop.
#include "sc/ui/main_window.h"

#include "sc/drivers/plc_icd.h"
#include "sc/ui/controls_panel.h"

#include <QApplication>
#include <QPushButton>
#include <QSignalSpy>
#include <QTest>

Q_DECLARE_METATYPE(sc::core::SystemState)
Q_DECLARE_METATYPE(sc::core::Request)

class TestMainWindow : public QObject {
    Q_OBJECT
private slots:
    void initTestCase() { qApp->setStyleSheet(sc::ui::consoleStyleSheet()); }

    void showsItsAreas()
    {
        sc::ui::MainWindow w;
        w.resize(1280, 720);
        w.show();
        QVERIFY(QTest::qWaitForWindowExposed(&w));
        for (QWidget *area : {w.cameraArea(), w.statusPanel(), w.controlsPanel()}) {
            QVERIFY(area->isVisible());
            QVERIFY2(area->width() > 100 && area->height() > 50, qPrintable(area->objectName()));
        }
        // Camera in the centre-left, status to its right, controls below both.
        QVERIFY(w.cameraArea()->geometry().right() < w.statusPanel()->geometry().left());
        QVERIFY(w.controlsPanel()->geometry().top() > w.cameraArea()->geometry().bottom());
        QVERIFY(w.estopButton()->isVisible());
        QVERIFY(w.grab().save(QStringLiteral(SURGEON_TEST_ARTIFACTS "/mainwindow.png")));
    }

    // HZ-041: the Drives button says and does what the drives need: "Drives off" in a powered
    // state and in a fault the console found (the PLC keeps them on, holding). In CONNECTED it
    // stays "Drives on" even while the PLC still reports them on for a moment after a Drives off
    // (a second click must not take the first back; the supervisor switches off drives that stay
    // on there by itself).
    void drivesButtonFollowsTheDrives_data()
    {
        using S = sc::core::SystemState;
        using R = sc::core::Request;
        QTest::addColumn<S>("state");
        QTest::addColumn<bool>("plcDrivesOn");
        QTest::addColumn<bool>("enabled");
        QTest::addColumn<R>("request"); // what a click asks for, when enabled
        QTest::newRow("Connected, drives off") << S::Connected << false << true << R::Enable;
        QTest::newRow("Connected, the PLC not yet off") << S::Connected << true << true << R::Enable;
        QTest::newRow("Ready") << S::Ready << true << true << R::Disable;
        QTest::newRow("Teleoperation") << S::Teleoperation << true << true << R::Disable;
        QTest::newRow("Fault, drives on (a console fault)") << S::Fault << true << true << R::Disable;
        QTest::newRow("Fault, drives off (the PLC's fault)") << S::Fault << false << false << R::Enable;
        QTest::newRow("E-stop") << S::EStop << false << false << R::Enable;
        QTest::newRow("Disconnected") << S::Disconnected << false << false << R::Enable;
    }
    void drivesButtonFollowsTheDrives()
    {
        QFETCH(sc::core::SystemState, state);
        QFETCH(bool, plcDrivesOn);
        QFETCH(bool, enabled);
        QFETCH(sc::core::Request, request);
        sc::ui::ControlsPanel panel;
        panel.show();
        QVERIFY(QTest::qWaitForWindowExposed(&panel));
        sc::drivers::ControlSnapshot s;
        s.state = state;
        s.plcStatus = plcDrivesOn ? sc::drivers::icd::status::Enabled : 0;
        panel.updateSnapshot(s);
        QCOMPARE(panel.enableButton()->isEnabled(), enabled);
        if (!enabled)
            return;
        QCOMPARE(panel.enableButton()->text().startsWith(QStringLiteral("Drives off")), request == sc::core::Request::Disable);
        QSignalSpy spy(&panel, &sc::ui::ControlsPanel::requestRaised);
        QTest::mouseClick(panel.enableButton(), Qt::LeftButton);
        QCOMPARE(spy.count(), 1);
        QCOMPARE(spy.at(0).at(0).value<sc::core::Request>(), request);
    }

    void estopFromButtonAndKeyboard()
    {
        sc::ui::MainWindow w;
        w.show();
        QVERIFY(QTest::qWaitForWindowExposed(&w));
        QSignalSpy spy(&w, &sc::ui::MainWindow::estopRequested);
        QTest::mousePress(w.estopButton(), Qt::LeftButton);
        QCOMPARE(spy.count(), 1); // on the press, before any release
        QTest::mouseRelease(w.estopButton(), Qt::LeftButton);
        QCOMPARE(spy.count(), 1); // and only once
        w.activateWindow();
        QTest::keyClick(&w, Qt::Key_F12);
        QCOMPARE(spy.count(), 2);
    }
};

QTEST_MAIN(TestMainWindow)
#include "tst_mainwindow.moc"
