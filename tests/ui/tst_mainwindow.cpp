// The main window starts offscreen and shows its three areas and the E-stop.
#include "sc/ui/main_window.h"

#include <QApplication>
#include <QPushButton>
#include <QSignalSpy>
#include <QTest>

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
