// Where the console's window opens: maximised on the primary screen, the last geometry when it
// still fits a screen, full screen when asked. Runs on a 1920×1080 offscreen screen
// (tests/app/screens/1920x1080.json, set in tests/app/layout.cmake).
#include "window_placement.h"

#include <QGuiApplication>
#include <QMainWindow>
#include <QScreen>
#include <QSettings>
#include <QTemporaryDir>
#include <QTest>

using namespace sc::app;

class TestWindowPlacement : public QObject {
    Q_OBJECT
    QTemporaryDir m_config;

private slots:
    void initTestCase()
    {
        QVERIFY(m_config.isValid());
        qputenv("XDG_CONFIG_HOME", m_config.path().toLocal8Bit()); // before the first QSettings
        QCOMPARE(QGuiApplication::primaryScreen()->geometry().size(), QSize(1920, 1080));
    }

    void firstStartIsMaximisedOnThePrimaryScreen()
    {
        QMainWindow w;
        showConsoleWindow(&w, false);
        QVERIFY(QTest::qWaitForWindowExposed(&w));
        QVERIFY(w.isMaximized());
        const QRect avail = QGuiApplication::primaryScreen()->availableGeometry();
        QVERIFY2(w.frameGeometry().width() >= avail.width() - 8 && w.frameGeometry().height() >= avail.height() - 8,
                 qPrintable(QStringLiteral("%1x%2").arg(w.width()).arg(w.height())));
    }

    void lastGeometryComesBack()
    {
        {
            QMainWindow w;
            w.setGeometry(200, 150, 1100, 700);
            w.show();
            QVERIFY(QTest::qWaitForWindowExposed(&w));
            saveConsoleWindowGeometry(&w);
        }
        QVERIFY(QFile::exists(m_config.filePath(QStringLiteral("surgeon-console/window.ini"))));
        QMainWindow again;
        showConsoleWindow(&again, false);
        QVERIFY(QTest::qWaitForWindowExposed(&again));
        QVERIFY(!again.isMaximized());
        QCOMPARE(again.geometry(), QRect(200, 150, 1100, 700));
    }

    void maximisedStaysMaximised()
    {
        {
            QMainWindow w;
            showConsoleWindow(&w, false);
            w.showMaximized();
            QVERIFY(QTest::qWaitForWindowExposed(&w));
            saveConsoleWindowGeometry(&w);
        }
        QMainWindow again;
        showConsoleWindow(&again, false);
        QVERIFY(QTest::qWaitForWindowExposed(&again));
        QVERIFY(again.isMaximized());
    }

    void geometryOffEveryScreenComesBackOnTheScreen()
    {
        // Saved on a second monitor that is gone now: the window comes back on the primary screen,
        // whole (restoreGeometry() moves it there), not off to the side where nobody sees it.
        {
            QMainWindow w;
            w.setGeometry(2500, 100, 1000, 700);
            saveConsoleWindowGeometry(&w);
        }
        QMainWindow again;
        showConsoleWindow(&again, false);
        QVERIFY(QTest::qWaitForWindowExposed(&again));
        QVERIFY2(QGuiApplication::primaryScreen()->availableGeometry().contains(again.frameGeometry()),
                 qPrintable(QStringLiteral("%1,%2 %3x%4 frame %5,%6 %7x%8").arg(again.x()).arg(again.y()).arg(again.width()).arg(again.height()).arg(again.frameGeometry().x()).arg(again.frameGeometry().y()).arg(again.frameGeometry().width()).arg(again.frameGeometry().height())));
    }

    void corruptSettingsAreIgnored()
    {
        {
            QSettings s(QSettings::IniFormat, QSettings::UserScope, QStringLiteral("surgeon-console"), QStringLiteral("window"));
            s.setValue(QString::fromLatin1(kWindowGeometryKey), QByteArray("not a geometry"));
        }
        QMainWindow w;
        showConsoleWindow(&w, false);
        QVERIFY(QTest::qWaitForWindowExposed(&w));
        QVERIFY(w.isMaximized());
    }

    void fullScreenWhenAsked()
    {
        QMainWindow w;
        showConsoleWindow(&w, true);
        QVERIFY(QTest::qWaitForWindowExposed(&w));
        QVERIFY(w.isFullScreen());
        QCOMPARE(w.geometry(), QGuiApplication::primaryScreen()->geometry());
        // Full screen is the configuration's choice: not stored as the next start's geometry.
        {
            QSettings s(QSettings::IniFormat, QSettings::UserScope, QStringLiteral("surgeon-console"), QStringLiteral("window"));
            s.setValue(QString::fromLatin1(kWindowGeometryKey), QByteArray());
        }
        saveConsoleWindowGeometry(&w);
        QSettings s(QSettings::IniFormat, QSettings::UserScope, QStringLiteral("surgeon-console"), QStringLiteral("window"));
        QVERIFY(s.value(QString::fromLatin1(kWindowGeometryKey)).toByteArray().isEmpty());
    }
};

QTEST_MAIN(TestWindowPlacement)
#include "tst_window_placement.moc"
