#pragma once
/// \file controls_panel.h
/// The surgeon's controls: drives, teleoperation, motion scale, tool profile, recording, fault and
/// E-stop reset, the technician screen. Buttons reflect what the current state allows; the panel
/// only asks (signals), the control loop decides.

#include "sc/drivers/control_loop.h"

#include <QWidget>

class QComboBox;
class QLabel;
class QPushButton;
class QSlider;

namespace sc::ui {

class ControlsPanel final : public QWidget {
    Q_OBJECT
public:
    explicit ControlsPanel(QWidget *parent = nullptr);

    void updateSnapshot(const drivers::ControlSnapshot &s);
    void setRecording(bool recording, bool paused);
    void setMotionScale(double scale);
    void setTool(core::ToolKind tool);

    QPushButton *enableButton() const { return m_enable; }
    QPushButton *teleopButton() const { return m_teleop; }
    QPushButton *resetButton() const { return m_reset; }
    QPushButton *recordButton() const { return m_record; }
    QPushButton *pauseButton() const { return m_pause; }
    QPushButton *snapshotButton() const { return m_snapshot; }
    QPushButton *technicianButton() const { return m_technician; }
    QSlider *scaleSlider() const { return m_scale; }
    QComboBox *toolCombo() const { return m_tool; }

signals:
    void requestRaised(sc::core::Request request);
    void motionScaleChanged(double scale);
    void toolChanged(sc::core::ToolKind tool);
    void recordToggled(bool start);
    void pauseToggled(bool pause);
    void snapshotRequested();
    void technicianRequested();

private:
    QPushButton *m_enable = nullptr;
    QPushButton *m_teleop = nullptr;
    QPushButton *m_reset = nullptr;
    QPushButton *m_record = nullptr;
    QPushButton *m_pause = nullptr;
    QPushButton *m_snapshot = nullptr;
    QPushButton *m_technician = nullptr;
    QSlider *m_scale = nullptr;
    QLabel *m_scaleLabel = nullptr;
    QComboBox *m_tool = nullptr;
    core::SystemState m_state = core::SystemState::Disconnected;
    bool m_drivesOn = false; ///< the Drives button switches them off (a powered state, or a fault with the PLC's drives on)
    bool m_recording = false;
    bool m_paused = false;
};

} // namespace sc::ui
