#include "window_placement.h"

#include <QGuiApplication>
#include <QScreen>
#include <QSettings>
#include <QWidget>

#include <algorithm>

namespace sc::app {
namespace {

/// Calls \a use with the console's window settings: ~/.config/surgeon-console/window.ini.
template <typename Use>
auto withSettings(Use use)
{
    QSettings s(QSettings::IniFormat, QSettings::UserScope, QStringLiteral("surgeon-console"), QStringLiteral("window"));
    return use(s);
}

/// The screen showing most of \a rect (the primary one when none does).
QScreen *screenOf(const QRect &rect)
{
    QScreen *best = QGuiApplication::primaryScreen();
    qint64 bestArea = 0;
    for (QScreen *screen : QGuiApplication::screens()) {
        const QRect common = screen->availableGeometry().intersected(rect);
        const qint64 area = common.isEmpty() ? 0 : qint64(common.width()) * common.height();
        if (area > bestArea) {
            best = screen;
            bestArea = area;
        }
    }
    return best;
}

} // namespace

void showConsoleWindow(QWidget *window, bool fullscreen)
{
    if (fullscreen) {
        if (const QScreen *primary = QGuiApplication::primaryScreen())
            window->setGeometry(primary->geometry());
        window->showFullScreen();
        return;
    }
    const QByteArray stored = withSettings([](QSettings &s) { return s.value(QString::fromLatin1(kWindowGeometryKey)).toByteArray(); });
    if (!stored.isEmpty() && window->restoreGeometry(stored)) {
        // restoreGeometry() also brought back a maximised state. A normal window is kept whole
        // on the screen that shows most of it; one larger than that screen is maximised there.
        if (!window->isMaximized()) {
            window->winId(); // the native window exists: its frame margins are known
            const QScreen *screen = screenOf(window->geometry());
            const QRect avail = screen ? screen->availableGeometry() : QRect();
            const QRect frame = window->frameGeometry();
            if (!avail.isEmpty() && (frame.width() > avail.width() || frame.height() > avail.height())) {
                window->setGeometry(avail);
                window->showMaximized();
                return;
            }
            if (!avail.isEmpty() && !avail.contains(frame)) {
                const QPoint inside(std::clamp(frame.x(), avail.left(), avail.right() + 1 - frame.width()),
                                    std::clamp(frame.y(), avail.top(), avail.bottom() + 1 - frame.height()));
                window->move(inside);
            }
        }
        window->show();
        return;
    }
    if (const QScreen *primary = QGuiApplication::primaryScreen())
        window->setGeometry(primary->availableGeometry());
    window->showMaximized();
}

void saveConsoleWindowGeometry(const QWidget *window)
{
    if (window->isFullScreen())
        return; // full screen is the configuration's choice, not a geometry to come back to
    withSettings([window](QSettings &s) {
        s.setValue(QString::fromLatin1(kWindowGeometryKey), window->saveGeometry());
        s.sync();
    });
}

} // namespace sc::app
