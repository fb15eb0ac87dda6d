#pragma once
/// \file main_window.h
/// The console's main window: camera view in the centre, status panel on the right, controls
/// along the bottom with an always-visible E-stop.

#include <QMainWindow>

class QLabel;
class QPushButton;
class QStackedWidget;

namespace sc::ui {

class MainWindow final : public QMainWindow {
    Q_OBJECT
public:
    explicit MainWindow(QWidget *parent = nullptr);

    QWidget *cameraArea() const { return m_cameraArea; }
    QWidget *statusPanel() const { return m_statusPanel; }
    QWidget *controlsPanel() const { return m_controlsPanel; }
    QPushButton *estopButton() const { return m_estopButton; }

    /// Replaces the content of the camera area (the window takes ownership).
    void setCameraWidget(QWidget *widget);
    /// Adds the status widget below the panel's heading (the window takes ownership).
    void setStatusWidget(QWidget *widget);
    /// Adds the controls to the left of the E-stop (the window takes ownership).
    void setControlsWidget(QWidget *widget);
    /// The page shown instead of the camera when the technician screen is open.
    void setTechnicianWidget(QWidget *widget);
    void showTechnician(bool show);
    bool technicianShown() const;

    /// Shows a one-line message in the status bar (also used for start-up errors).
    void showMessage(const QString &text);

signals:
    void estopRequested();

private:
    QWidget *m_cameraArea = nullptr;
    QStackedWidget *m_centre = nullptr;
    QWidget *m_cameraPage = nullptr;
    QWidget *m_statusPanel = nullptr;
    QWidget *m_controlsPanel = nullptr;
    QPushButton *m_estopButton = nullptr;
};

/// The console's dark, high-contrast style sheet (large type for the operating room).
QString consoleStyleSheet();

} // namespace sc::ui
