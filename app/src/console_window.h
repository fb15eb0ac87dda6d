#pragma once
/// \file console_window.h
/// Puts the console's parts on screen: builds the main window around a ConsoleSystem and wires
/// the widgets' requests to the control loop, the keyboard to the jog input, and snapshots back.

#include <QObject>
#include <QPointer>

#include <memory>

namespace sc::ui {
class MainWindow;
class StatusPanel;
class ControlsPanel;
class CameraView;
class ValidationPage;
class SelfTestPage;
} // namespace sc::ui

namespace sc::drivers {
struct ControlSnapshot;
}

namespace sc::app {

class ConsoleSystem;
class ValidationLauncher;
class SelfTestLauncher;

class ConsoleWindow final : public QObject {
    Q_OBJECT
public:
    explicit ConsoleWindow(ConsoleSystem &system, QObject *parent = nullptr);
    ~ConsoleWindow() override;

    ui::MainWindow *window() const { return m_window.get(); }
    ui::StatusPanel *status() const { return m_status; }
    ui::ControlsPanel *controls() const { return m_controls; }
    ui::CameraView *camera() const { return m_camera; }
    QWidget *technician() const { return m_technician; }
    /// The technician's Validation tab and the launcher that runs it (docs/validation.md).
    ui::ValidationPage *validationPage() const { return m_validation; }
    ValidationLauncher *validationLauncher() const { return m_validationLauncher; }
    ui::SelfTestPage *selfTestPage() const { return m_selfTestPage; }
    SelfTestLauncher *selfTestLauncher() const { return m_selfTestLauncher; }

protected:
    bool eventFilter(QObject *watched, QEvent *event) override;

private:
    void wireLoop();
    void updateSelfTestStatus();
    void checkEventLog();
    void onSnapshot(const drivers::ControlSnapshot &snapshot);
    void toggleRecording(bool start);

    ConsoleSystem &m_system;
    std::unique_ptr<ui::MainWindow> m_window;
    ui::StatusPanel *m_status = nullptr;
    ui::ControlsPanel *m_controls = nullptr;
    ui::CameraView *m_camera = nullptr;
    QWidget *m_technician = nullptr;
    ui::ValidationPage *m_validation = nullptr;
    ValidationLauncher *m_validationLauncher = nullptr;
    ui::SelfTestPage *m_selfTestPage = nullptr;
    SelfTestLauncher *m_selfTestLauncher = nullptr;
    quint64 m_eventLogErrorsShown = 0;
    quint32 m_pendingApply = 0;
};

} // namespace sc::app
