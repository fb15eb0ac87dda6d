#pragma once
/// \file window_placement.h
/// Where the console's window opens: full screen when asked (`--fullscreen`, `ui.fullscreen`),
/// else where it was last closed (QSettings), else maximised on the primary screen. A stored
/// geometry off every screen (a monitor unplugged) comes back whole on a screen, and one that
/// cannot be read is ignored.

#include <QString>

class QWidget;

namespace sc::app {

/// The QSettings key of the stored geometry (saveGeometry()).
inline constexpr const char *kWindowGeometryKey = "window/geometry";

/// Shows \a window as described above.
void showConsoleWindow(QWidget *window, bool fullscreen);
/// Stores \a window's geometry for the next start (called when it closes).
void saveConsoleWindowGeometry(const QWidget *window);

} // namespace sc::app
