// Every screen of the console laid out at a real screen size: the surgeon screen (connected, and
// with a fault and its hint showing), the technician's PIN page, each technician page and the
// Change PIN page. The screen comes from the platform (tests/app/layout.cmake registers this test
// once per size: 1280×720, 1920×1080, 3840×2160 at 200 %); the window is maximised on it.
// Each screen is saved as build/test-artifacts/layout/<size>/<screen>.png and checked:
//  - no visible widget overlaps another (siblings or cousins, not parent and child);
//  - every widget lies inside the window;
//  - no label or button shows less than its text (a wrapped label as tall as its text needs);
//  - no tab bar needs scroll arrows.
#include "console_system.h"
#include "console_window.h"
#include "window_placement.h"

#include "sc/drivers/control_loop.h"
#include "sc/drivers/plc_simulator.h"
#include "sc/drivers/recording_reader.h"
#include "sc/ui/controls_panel.h"
#include "sc/ui/main_window.h"
#include "sc/ui/page_navigator.h"
#include "sc/ui/status_panel.h"
#include "sc/ui/review_window.h"
#include "sc/ui/technician/calibration_page.h"
#include "sc/ui/technician/pin_pages.h"
#include "sc/ui/technician_panel.h"

#include <QAbstractButton>
#include <QAbstractItemView>
#include <QAbstractSlider>
#include <QAbstractSpinBox>
#include <QApplication>
#include <QComboBox>
#include <QDir>
#include <QGraphicsView>
#include <QLabel>
#include <QLineEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QScreen>
#include <QScrollArea>
#include <QScrollBar>
#include <QSignalSpy>
#include <QStyle>
#include <QTableView>
#include <QHeaderView>
#include <QTabBar>
#include <QTemporaryDir>
#include <QTest>
#include <QToolButton>

using namespace sc;

namespace {

/// The widgets a user reads or clicks: walked down from \a root, not into the insides of
/// composite widgets (a spin box's line edit, a view's viewport, a tab bar's buttons).
void collectLeaves(QWidget *root, QList<QWidget *> &out)
{
    for (QObject *o : root->children()) {
        auto *w = qobject_cast<QWidget *>(o);
        if (!w || w->isWindow() || !w->isVisible())
            continue;
        const bool leaf = qobject_cast<QLabel *>(w) || qobject_cast<QAbstractButton *>(w) || qobject_cast<QLineEdit *>(w)
                          || qobject_cast<QAbstractSpinBox *>(w) || qobject_cast<QComboBox *>(w) || qobject_cast<QProgressBar *>(w)
                          || qobject_cast<QAbstractSlider *>(w) || qobject_cast<QAbstractItemView *>(w)
                          || qobject_cast<QGraphicsView *>(w) || qobject_cast<QTabBar *>(w);
        if (leaf)
            out << w;
        else if (auto *area = qobject_cast<QScrollArea *>(w); area && area->widget())
            collectLeaves(area->widget(), out);
        else
            collectLeaves(w, out);
    }
}

QString describe(const QWidget *w)
{
    QString text;
    if (auto *l = qobject_cast<const QLabel *>(w))
        text = l->text();
    else if (auto *b = qobject_cast<const QAbstractButton *>(w))
        text = b->text();
    text = text.left(40).replace(QLatin1Char('\n'), QLatin1Char(' '));
    return QStringLiteral("%1 %2 \"%3\"").arg(QString::fromLatin1(w->metaObject()->className()), w->objectName(), text);
}

/// The problems of the window's current screen, one line each.
QStringList layoutProblems(QWidget *window)
{
    QStringList problems;
    // A window whose layout needs more than the screen is cut by the screen's edge.
    const QScreen *screen = window->screen();
    if (screen && (window->width() > screen->availableGeometry().width() || window->height() > screen->availableGeometry().height()))
        problems << QStringLiteral("the window is %1x%2, the screen %3x%4").arg(window->width()).arg(window->height())
                        .arg(screen->availableGeometry().width()).arg(screen->availableGeometry().height());
    QList<QWidget *> leaves;
    collectLeaves(window, leaves);
    const QRect bounds = window->rect();
    QList<QRect> rects;
    for (QWidget *w : leaves) {
        QRect r(w->mapTo(window, QPoint(0, 0)), w->size());
        // Inside a scroll area only the part in its viewport shows.
        for (QWidget *p = w->parentWidget(); p && p != window; p = p->parentWidget())
            if (auto *area = qobject_cast<QScrollArea *>(p))
                r &= QRect(area->viewport()->mapTo(window, QPoint(0, 0)), area->viewport()->size());
        rects << r;
        if (!r.isEmpty() && !bounds.contains(r))
            problems << QStringLiteral("outside the window: %1 at %2,%3 %4x%5").arg(describe(w)).arg(r.x()).arg(r.y()).arg(r.width()).arg(r.height());
        if (auto *l = qobject_cast<QLabel *>(w); l && !l->text().isEmpty() && l->pixmap().isNull()) {
            if (l->wordWrap()) {
                const int needed = l->heightForWidth(l->width());
                if (l->height() + 1 < needed)
                    problems << QStringLiteral("text cut: %1 is %2 px high, needs %3").arg(describe(l)).arg(l->height()).arg(needed);
            } else if (l->width() + 1 < l->minimumSizeHint().width() || l->height() + 1 < l->minimumSizeHint().height()) {
                problems << QStringLiteral("text cut: %1 is %2x%3, needs %4x%5").arg(describe(l)).arg(l->width()).arg(l->height())
                                .arg(l->minimumSizeHint().width()).arg(l->minimumSizeHint().height());
            }
        }
        if (auto *b = qobject_cast<QAbstractButton *>(w); b && !b->text().isEmpty() && b->width() + 1 < b->sizeHint().width())
            problems << QStringLiteral("text cut: %1 is %2 px wide, needs %3").arg(describe(b)).arg(b->width()).arg(b->minimumSizeHint().width());
        if (auto *bar = qobject_cast<QTabBar *>(w))
            for (QToolButton *arrow : bar->findChildren<QToolButton *>())
                if (arrow->isVisible())
                    problems << QStringLiteral("tab bar needs scroll arrows: %1").arg(describe(bar));
    }
    // A form or a table that scrolls sideways hides columns a user must find: only vertical
    // scrolling (a long list, a long form) is allowed.
    for (QAbstractScrollArea *area : window->findChildren<QAbstractScrollArea *>())
        if (area->isVisible() && area->horizontalScrollBar()->isVisible())
            problems << QStringLiteral("scrolls sideways: %1 %2 shows %3 of %4 px").arg(QString::fromLatin1(area->metaObject()->className()), area->objectName())
                            .arg(area->viewport()->width()).arg(area->horizontalScrollBar()->maximum() + area->viewport()->width());
    // A table's cells are read: none is cut, unless its rows grow to their wrapped text or the
    // view says the whole text is shown elsewhere (the event log's detail line).
    for (QTableView *table : window->findChildren<QTableView *>()) {
        if (!table->isVisible() || !table->model() || table->property("cellsShownElsewhere").toBool()
            || table->verticalHeader()->sectionResizeMode(0) == QHeaderView::ResizeToContents)
            continue;
        const QFontMetrics fm(table->font());
        const int margin = 2 * (table->style()->pixelMetric(QStyle::PM_FocusFrameHMargin, nullptr, table) + 1);
        const int firstRow = std::max(0, table->rowAt(0));
        const int lastRow = table->rowAt(table->viewport()->height() - 1) < 0 ? table->model()->rowCount() - 1
                                                                               : table->rowAt(table->viewport()->height() - 1);
        for (int r = firstRow; r <= lastRow; ++r)
            for (int c = 0; c < table->model()->columnCount(); ++c) {
                const QString text = table->model()->index(r, c).data(Qt::DisplayRole).toString();
                if (table->isColumnHidden(c) || text.isEmpty())
                    continue;
                int needed = 0;
                for (const QString &line : text.split(QLatin1Char('\n')))
                    needed = std::max(needed, fm.horizontalAdvance(line) + margin);
                if (table->columnWidth(c) < needed)
                    problems << QStringLiteral("cell cut: %1 row %2 column %3 \"%4\" is %5 px wide, needs %6")
                                    .arg(table->objectName()).arg(r).arg(c).arg(text.left(40)).arg(table->columnWidth(c)).arg(needed);
            }
    }
    for (qsizetype i = 0; i < leaves.size(); ++i)
        for (qsizetype j = i + 1; j < leaves.size(); ++j) {
            if (leaves[i]->isAncestorOf(leaves[j]) || leaves[j]->isAncestorOf(leaves[i]))
                continue;
            const QRect common = rects[i] & rects[j];
            if (common.width() > 1 && common.height() > 1)
                problems << QStringLiteral("overlap %1x%2: %3 and %4").arg(common.width()).arg(common.height()).arg(describe(leaves[i]), describe(leaves[j]));
        }
    return problems;
}

} // namespace

class TestLayout : public QObject {
    Q_OBJECT
    QTemporaryDir m_dir;
    QString m_artifacts;
    std::unique_ptr<app::ConsoleSystem> m_system;
    std::unique_ptr<app::ConsoleWindow> m_console;

    ui::TechnicianPanel *technician() const { return static_cast<ui::TechnicianPanel *>(m_console->technician()); }

    /// Saves the screen as \a name and fails with every problem found.
    void check(const QString &name, QWidget *window = nullptr)
    {
        if (!window)
            window = m_console->window();
        QTest::qWait(250); // the 10 Hz refresh has run, layouts settled
        QVERIFY(window->grab().save(m_artifacts + QLatin1Char('/') + name + QStringLiteral(".png")));
        const QStringList problems = layoutProblems(window);
        QVERIFY2(problems.isEmpty(), qPrintable(name + QStringLiteral(":\n  ") + problems.join(QStringLiteral("\n  "))));
    }

private slots:
    void initTestCase()
    {
        QVERIFY(m_dir.isValid());
        qputenv("SURGEON_DATA_DIR", m_dir.path().toLocal8Bit());
        qputenv("XDG_CONFIG_HOME", m_dir.path().toLocal8Bit());
        qputenv("SPNAV_SOCKET", m_dir.filePath(QStringLiteral("no-spacenavd.sock")).toLocal8Bit());
        const QScreen *screen = QGuiApplication::primaryScreen();
        const QSize physical = screen->geometry().size() * screen->devicePixelRatio();
        m_artifacts = QStringLiteral(SURGEON_TEST_ARTIFACTS "/layout/%1x%2").arg(physical.width()).arg(physical.height());
        QVERIFY(QDir().mkpath(m_artifacts));
        qApp->setStyleSheet(ui::consoleStyleSheet());

        drivers::Config config = drivers::ConfigStore::defaults();
        config.camera.source = QStringLiteral("synthetic");
        config.camera.width = 960; // the camera's resolution is not what is checked here; a
        config.camera.height = 540; // smaller frame keeps the loaded test machine responsive
        config.recording.directory = m_dir.filePath(QStringLiteral("rec"));
        app::ConsoleOptions options;
        options.simulate = true;
        m_system = std::make_unique<app::ConsoleSystem>(config, options);
        QString error;
        QVERIFY2(m_system->start(&error), qPrintable(error));
        m_console = std::make_unique<app::ConsoleWindow>(*m_system);
        app::showConsoleWindow(m_console->window(), false);
        QVERIFY(QTest::qWaitForWindowExposed(m_console->window()));
        QVERIFY(m_console->window()->isMaximized());
        QTRY_COMPARE_WITH_TIMEOUT(m_system->loop()->latest().state, core::SystemState::Connected, 10000);
    }

    void cleanupTestCase()
    {
        m_console.reset();
        if (m_system)
            m_system->shutdown();
    }

    void surgeonScreen()
    {
        check(QStringLiteral("surgeon-connected"));
    }

    void surgeonScreenWithAFault()
    {
        // Drives on, then a drive fault: the longest texts the status panel shows at once.
        m_system->loop()->request(core::Request::Enable, QStringLiteral("test"));
        QTRY_COMPARE_WITH_TIMEOUT(m_system->loop()->latest().state, core::SystemState::Enabled, 5000);
        m_system->plcSimulator()->setFault(drivers::PlcSimFault::DriveFault, 1, true);
        QTRY_COMPARE_WITH_TIMEOUT(m_system->loop()->latest().state, core::SystemState::Fault, 5000);
        // What clears it is said once: the fault text ends with it, no second "To clear" line.
        const QString hint = m_system->loop()->latest().clearHint;
        QVERIFY(!hint.isEmpty());
        QTest::qWait(300); // the panel's next refresh
        int said = 0;
        for (const QLabel *l : m_console->status()->findChildren<QLabel *>())
            said += l->isVisible() && l->text().contains(hint.toHtmlEscaped()) ? 1 : 0;
        QCOMPARE(said, 1);
        check(QStringLiteral("surgeon-fault"));
        m_system->plcSimulator()->setFault(drivers::PlcSimFault::DriveFault, 1, false);
        QTRY_VERIFY_WITH_TIMEOUT((m_system->loop()->request(core::Request::ResetFault, QStringLiteral("test")),
                                  m_system->loop()->latest().state != core::SystemState::Fault), 10000);
    }

    void technicianPinPage()
    {
        QTest::mouseClick(m_console->controls()->technicianButton(), Qt::LeftButton);
        QTRY_VERIFY(technician()->pinPage()->isVisible());
        check(QStringLiteral("technician-pin"));
    }

    void technicianPages_data()
    {
        QTest::addColumn<int>("index");
        // Unlock once; each row is one page of the side list.
        technician()->pinPage()->edit()->setText(QStringLiteral("246810"));
        QTest::mouseClick(technician()->pinPage()->unlockButton(), Qt::LeftButton);
        QTRY_VERIFY_WITH_TIMEOUT(technician()->isUnlocked(), 10000);
        ui::PageNavigator *pages = technician()->pages();
        QVERIFY(pages->count() >= 9);
        for (int i = 0; i < pages->count(); ++i)
            QTest::newRow(qPrintable(pages->pageTitle(i).remove(QLatin1Char('&')))) << i;
    }
    void technicianPages()
    {
        QFETCH(int, index);
        ui::PageNavigator *pages = technician()->pages();
        pages->setCurrentIndex(index);
        QCOMPARE(pages->currentIndex(), index);
        check(QStringLiteral("technician-%1").arg(pages->pageTitle(index).remove(QLatin1Char('&')).toLower().replace(QLatin1Char(' '), QLatin1Char('-'))));
    }

    void changePinPage()
    {
        QTest::mouseClick(technician()->changePinButton(), Qt::LeftButton);
        QTRY_VERIFY(technician()->changePinPage()->isVisible());
        check(QStringLiteral("technician-change-pin"));
        QTest::mouseClick(technician()->changePinPage()->cancelButton(), Qt::LeftButton);
    }

    // The session review (--replay) is a screen of its own: two seconds recorded by the Record
    // button, opened maximised as the command opens it.
    void reviewWindow()
    {
        QTest::mouseClick(m_console->controls()->technicianButton(), Qt::LeftButton); // back to the camera
        QTest::mouseClick(m_console->controls()->recordButton(), Qt::LeftButton);
        QTest::qWait(2000);
        QTest::mouseClick(m_console->controls()->recordButton(), Qt::LeftButton);
        QTest::qWait(500); // the recorder closes its file
        auto reader = std::make_unique<drivers::RecordingReader>();
        QString error;
        QVERIFY2(reader->open(m_dir.filePath(QStringLiteral("rec")), &error), qPrintable(error));
        ui::ReviewWindow review(std::move(reader), {m_dir.path()});
        QSignalSpy scanned(&review, &ui::ReviewWindow::scanFinished);
        review.showMaximized();
        QVERIFY(QTest::qWaitForWindowExposed(&review));
        QVERIFY(scanned.count() > 0 || scanned.wait(10000));
        check(QStringLiteral("review-window"), &review);
    }
};

QTEST_MAIN(TestLayout)
#include "tst_layout.moc"
