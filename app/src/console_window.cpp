#include "console_window.h"

#include "console_system.h"
#include "self_test.h"
#include "validation_run.h"

#include "sc/drivers/camera_source.h"
#include "sc/drivers/control_loop.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/keyboard_jog_input.h"
#include "sc/drivers/recorder.h"
#include "sc/ui/camera_view.h"
#include "sc/ui/controls_panel.h"
#include "sc/ui/main_window.h"
#include "sc/ui/status_panel.h"
#include "sc/ui/technician/calibration_page.h"
#include "sc/ui/technician_panel.h"
#include "sc/ui/technician/input_settings_panel.h"
#include "sc/ui/technician/jog_pad.h"
#include "sc/ui/technician/self_test_page.h"
#include "sc/ui/technician/validation_page.h"
#include "sc/drivers/spacemouse_input.h"

#include "sc/ui/page_navigator.h"
#include "sc/drivers/plc_client.h"
#include "sc/drivers/plc_parameters.h"

#include <QApplication>
#include <QDir>
#include <QTimer>
#include <QKeyEvent>
#include <QSlider>

namespace sc::app {

ConsoleWindow::ConsoleWindow(ConsoleSystem &system, QObject *parent) : QObject(parent), m_system(system)
{
    m_window = std::make_unique<ui::MainWindow>();
    m_camera = new ui::CameraView;
    m_camera->setSource(system.camera());
    m_window->setCameraWidget(m_camera);
    m_status = new ui::StatusPanel(system.config());
    m_window->setStatusWidget(m_status);
    connect(m_status, &ui::StatusPanel::remoteToggled, this, [this](bool on) {
        if (m_system.loop())
            m_system.loop()->setRemoteGrant(on, QStringLiteral("operator"));
    });
    m_controls = new ui::ControlsPanel;
    m_controls->setMotionScale(system.config().teleop.motionScale);
    m_controls->setTool(system.config().robot.activeTool);
    m_window->setControlsWidget(m_controls);
    m_window->showMessage(system.options().simulate
                              ? tr("Simulated robot — PLC %1, Pico %2").arg(system.config().plc.endpoint.toString(), system.config().pico.endpoint.toString())
                              : tr("Robot — PLC %1, Pico %2").arg(system.config().plc.endpoint.toString(), system.config().pico.endpoint.toString()));

    auto *tech = new ui::TechnicianPanel(system.eventLog());
    tech->setConfig(system.config(), system.configPath());
    // The wrong-entry count and the lock-out outlive the process: they are kept in the data directory.
    tech->setAuth(system.config().technician, QDir(dataDirectory()).filePath(QStringLiteral("technician-access.json")));
    m_window->setTechnicianWidget(tech);
    m_technician = tech;
    // 3D-mouse settings and the on-screen jog pad live beside the technician pages.
    auto *inputPanel = new ui::InputSettingsPanel;
    inputPanel->setSettings(system.config().input);
    inputPanel->setSource(system.spaceMouse());
    tech->pages()->addPage(inputPanel, tr("3D &mouse"));
    auto *jog = new ui::JogPad;
    jog->setInput(system.keyboard());
    tech->pages()->addPage(jog, tr("&Jog"));
    // The functional validation: in process, through the console's own control loop.
    m_validation = new ui::ValidationPage;
    tech->pages()->addPage(m_validation, tr("&Validation"));
    m_validationLauncher = new ValidationLauncher(system, this);
    connect(m_validation, &ui::ValidationPage::runRequested, this, [this](const QString &mode, bool scurve) {
        QString error;
        if (!m_validationLauncher->start(mode, scurve, &error))
            m_validation->showRefused(error);
    });
    connect(m_validation, &ui::ValidationPage::abortRequested, m_validationLauncher, &ValidationLauncher::abort);
    connect(m_validationLauncher, &ValidationLauncher::started, m_validation,
            [this](const QString &dir, const QStringList &) {
                m_validation->showStarted(dir);
                m_window->showMessage(tr("Validation running through the control loop; results in %1").arg(dir));
            });
    // The pre-operative self-test: the same code as --self-test, through this console's loop.
    m_selfTestPage = new ui::SelfTestPage;
    tech->pages()->addPage(m_selfTestPage, tr("Self-&test"));
    m_selfTestLauncher = new SelfTestLauncher(system, this);
    auto toRow = [](const SelfTestCheck &c) {
        return ui::ChecklistRow{c.id, c.group, c.title, c.limit, c.figure, c.detail, QString::fromLatin1(toString(c.verdict))};
    };
    auto showPlan = [this, toRow] {
        std::vector<ui::ChecklistRow> rows;
        for (const SelfTestCheck &c : SelfTest::plan(m_system.config()))
            rows.push_back(toRow(c));
        m_selfTestPage->setPlan(rows);
    };
    showPlan();
    connect(m_selfTestPage, &ui::SelfTestPage::runRequested, this, [this, showPlan](bool motion) {
        showPlan();
        QString error;
        if (!m_selfTestLauncher->start(motion, &error)) {
            m_selfTestPage->showResult(false, tr("Not started: %1").arg(error));
            return;
        }
        m_selfTestPage->setRunning(true);
    });
    connect(m_selfTestPage, &ui::SelfTestPage::abortRequested, m_selfTestLauncher, &SelfTestLauncher::abort);
    connect(m_selfTestLauncher, &SelfTestLauncher::checkUpdated, this,
            [this, toRow](const SelfTestCheck &c) { m_selfTestPage->updateRow(toRow(c)); });
    connect(m_selfTestLauncher, &SelfTestLauncher::finished, this, [this](int code, const QString &text) {
        m_selfTestPage->setRunning(false);
        m_selfTestPage->showResult(code == 0, text);
        updateSelfTestStatus();
    });
    auto *selfTestAge = new QTimer(this); // "passed 12 min ago" ages on the surgeon screen
    selfTestAge->setInterval(10000);
    connect(selfTestAge, &QTimer::timeout, this, &ConsoleWindow::updateSelfTestStatus);
    auto *logCheck = new QTimer(this);
    logCheck->setInterval(1000);
    connect(logCheck, &QTimer::timeout, this, &ConsoleWindow::checkEventLog);
    logCheck->start();
    selfTestAge->start();
    updateSelfTestStatus();
    connect(m_validationLauncher, &ValidationLauncher::outputLine, m_validation, &ui::ValidationPage::appendLog);
    connect(m_validationLauncher, &ValidationLauncher::finished, m_validation,
            [this](int code, const QString &message, const QString &dir) {
                m_validation->showFinished(code, message, dir);
                m_window->showMessage(tr("Validation finished: %1").arg(message));
            });
    connect(inputPanel, &ui::InputSettingsPanel::applyRequested, this, [this](const drivers::InputSettings &in) {
        drivers::Config next = m_system.config();
        next.input = in;
        next.revision += 1;
        if (!m_system.configPath().isEmpty()) {
            if (auto err = drivers::ConfigStore::save(m_system.configPath(), next)) {
                m_window->showMessage(tr("3D-mouse settings not saved: %1").arg(err->message()));
                return;
            }
        }
        QString error;
        if (!m_system.applyConfig(next, &error)) {
            m_window->showMessage(tr("3D-mouse settings not applied: %1").arg(error));
            return;
        }
        m_system.spaceMouse()->setFullScale(in.fullScale);
        m_window->showMessage(m_system.configPath().isEmpty() ? tr("3D-mouse settings applied (built-in configuration: not saved to a file)")
                                                              : tr("3D-mouse settings saved and applied"));
    });
    connect(tech, &ui::TechnicianPanel::homeRequested, this,
            [this](quint8 mask) { m_system.loop()->requestHome(mask, QStringLiteral("technician")); });
    connect(tech, &ui::TechnicianPanel::applyToPlcRequested, this, [this, tech](const drivers::Config &cfg) {
        QString error;
        if (const std::uint32_t id = m_system.applyPlcParameters(cfg, &error))
            m_pendingApply = id;
        else
            tech->calibrationPage()->showApplyResult(false, error);
    });
    connect(m_system.plc(), &drivers::PlcClient::parametersFinished, this,
            [this, tech](quint32 id, const drivers::PlcError &result) {
                if (id != m_pendingApply)
                    return;
                tech->calibrationPage()->showApplyResult(result.ok(), result.ok() ? tr("every value identical")
                                                               : result.describe());
                m_system.eventLog()->log(drivers::EventKind::Config, QStringLiteral("technician"),
                                         result.ok() ? tr("parameters applied to the PLC and verified")
                                                     : tr("parameters not applied: %1").arg(result.describe()));
            });
    connect(tech, &ui::TechnicianPanel::pinChangeFinished, this, [this, tech](bool ok, const QString &) {
        if (!ok)
            return;
        drivers::Config shown = m_system.config(); // the security warning follows the new PIN at once
        shown.technician = tech->config().technician;
        m_status->setConfig(shown);
    });
    connect(tech, &ui::TechnicianPanel::configSaved, this, [this](const drivers::Config &cfg) {
        QString error;
        if (!m_system.applyConfig(cfg, &error))
            m_window->showMessage(tr("Saved; takes effect when the drives are off: %1").arg(error));
    });
    connect(m_window.get(), &ui::MainWindow::estopRequested, this,
            [this] { m_system.loop()->emergencyStop(QStringLiteral("E-stop button")); });
    connect(m_controls, &ui::ControlsPanel::requestRaised, this,
            [this](core::Request r) { m_system.loop()->request(r, QStringLiteral("surgeon")); });
    connect(m_controls, &ui::ControlsPanel::motionScaleChanged, this, [this](double s) {
        m_system.loop()->setMotionScale(s);
        m_system.eventLog()->log(drivers::EventKind::Operator, QStringLiteral("surgeon"),
                                 tr("motion scale %1").arg(s, 0, 'f', 2));
    });
    connect(m_controls, &ui::ControlsPanel::toolChanged, this, [this](core::ToolKind tool) {
        QString error;
        if (!m_system.setTool(tool, &error)) {
            m_window->showMessage(tr("Tool profile not changed: %1").arg(error));
            m_controls->setTool(m_system.config().robot.activeTool);
        }
    });
    connect(m_controls, &ui::ControlsPanel::recordToggled, this, &ConsoleWindow::toggleRecording);
    connect(m_controls, &ui::ControlsPanel::pauseToggled, this, [this](bool pause) {
        if (pause)
            m_system.recorder()->pause();
        else
            m_system.recorder()->resume();
        m_controls->setRecording(m_system.recorder()->isRecording(), pause);
    });
    connect(m_controls, &ui::ControlsPanel::snapshotRequested, this, [this] {
        const QString path = m_system.recorder()->snapshot(); // recording.directory, leading ~ expanded
        m_window->showMessage(path.isEmpty() ? tr("Snapshot failed: %1").arg(m_system.recorder()->errorString())
                                             : tr("Snapshot saved: %1").arg(path));
    });
    connect(m_controls, &ui::ControlsPanel::technicianRequested, this, [this] {
        const bool show = !m_window->technicianShown();
        m_window->showTechnician(show);
        if (!show)
            static_cast<ui::TechnicianPanel *>(m_technician)->leave(); // leaving the screen logs out
    });
    connect(m_system.recorder(), &drivers::Recorder::stopped, this, [this](const QString &reason) {
        m_controls->setRecording(false, false);
        if (reason.isEmpty())
            return;
        // A recording that stopped by itself (disk full, camera lost) is a fault of the record:
        // in the event log too, not only on the status bar.
        m_system.eventLog()->log(drivers::EventKind::Fault, QStringLiteral("recorder"), reason);
        // The recorder's reasons mostly say "recording stopped: …" themselves: never twice.
        QString text = reason.startsWith(QLatin1String("recording stopped"), Qt::CaseInsensitive)
                           ? reason : tr("recording stopped: %1").arg(reason);
        text[0] = text[0].toUpper();
        m_window->showMessage(text);
    });
    connect(&m_system, &ConsoleSystem::loopRecreated, this, &ConsoleWindow::wireLoop);
    wireLoop();
    qApp->installEventFilter(this);
}

ConsoleWindow::~ConsoleWindow()
{
    qApp->removeEventFilter(this);
}

void ConsoleWindow::checkEventLog()
{
    // The audit trail itself: lost writes (a full or failing disk) are said at once, with the count.
    const quint64 errors = m_system.eventLog()->writeErrors();
    if (errors == m_eventLogErrorsShown)
        return;
    m_eventLogErrorsShown = errors;
    m_window->showMessage(tr("Event log: %1 %2 could not be written to %3 (disk full or failing?)")
                              .arg(errors).arg(errors == 1 ? tr("event") : tr("events"), m_system.eventLog()->path()));
    m_status->setEventLogProblem(tr("⚠ Event log: %1 lost").arg(errors));
}

void ConsoleWindow::updateSelfTestStatus()
{
    const ConsoleSystem::SelfTestRecord &r = m_system.lastSelfTest();
    const auto rule = m_system.config().safety.requireSelfTest;
    if (rule == drivers::SafetySettings::SelfTestRule::Off && !r.ran) {
        m_status->setSelfTest(QString(), false);
        return;
    }
    if (!r.ran) {
        m_status->setSelfTest(rule == drivers::SafetySettings::SelfTestRule::Block
                                  ? tr("Self-test: not run in this session — required before teleoperation")
                                  : tr("Self-test: not run in this session"),
                              true);
        return;
    }
    const qint64 minutes = r.at.secsTo(QDateTime::currentDateTime()) / 60;
    const QString age = minutes < 1 ? tr("just now") : tr("%1 min ago").arg(minutes);
    m_status->setSelfTest(r.passed ? tr("Self-test: passed %1").arg(age) : tr("Self-test: FAILED %1").arg(age), !r.passed);
}

void ConsoleWindow::wireLoop()
{
    connect(m_system.loop(), &drivers::ControlLoop::snapshotPublished, this, &ConsoleWindow::onSnapshot,
            Qt::QueuedConnection);
    m_status->setConfig(m_system.config());
}

void ConsoleWindow::toggleRecording(bool start)
{
    drivers::Recorder *rec = m_system.recorder();
    if (start) {
        const QString dir = m_system.config().recording.directory;
        if (!rec->start()) { // recording.directory, leading ~ expanded by the recorder
            m_window->showMessage(tr("Recording not started: %1").arg(rec->errorString()));
            return;
        }
        m_system.eventLog()->log(drivers::EventKind::Operator, QStringLiteral("surgeon"), tr("recording started in %1").arg(dir));
    } else {
        rec->stop();
        m_system.eventLog()->log(drivers::EventKind::Operator, QStringLiteral("surgeon"), tr("recording stopped"));
    }
    m_controls->setRecording(rec->isRecording(), false);
}

void ConsoleWindow::onSnapshot(const drivers::ControlSnapshot &snapshot)
{
    // The camera's health is known here, on the GUI side: show it now, and hand it to the loop
    // for the recordings and the technician's diagnostics.
    drivers::ControlSnapshot s = snapshot;
    drivers::LinkView cam;
    const auto state = m_system.camera()->state();
    cam.health = state == drivers::CameraSource::State::Running ? drivers::LinkHealth::Up
               : state == drivers::CameraSource::State::Opening ? drivers::LinkHealth::Connecting
               : state == drivers::CameraSource::State::Lost ? drivers::LinkHealth::Lost : drivers::LinkHealth::Down;
    const auto stats = m_system.camera()->stats();
    cam.detail = state == drivers::CameraSource::State::Running
                     ? QStringLiteral("%1 fps").arg(stats.measuredFps, 0, 'f', 1)
                     : m_system.camera()->stateReason();
    m_system.loop()->setCameraHealth(cam);
    s.camera = cam;
    m_status->updateSnapshot(s);
    static_cast<ui::TechnicianPanel *>(m_technician)->updateSnapshot(s);
    m_controls->updateSnapshot(s);
    ui::CameraOverlay o;
    o.stateText = QString::fromLatin1(core::describe(s.state)).toUpper();
    o.stateColor = ui::stateColor(s.state);
    o.insertion_mm = s.insertion * 1e3;
    o.tip_mm = {s.tip.x() * 1e3, s.tip.y() * 1e3, s.tip.z() * 1e3};
    o.showKinematics = s.tipValid;
    drivers::Recorder *rec = m_system.recorder();
    o.recording = rec->isRecording();
    o.recordingSeconds = rec->stats().elapsedS;
    m_camera->setOverlay(o);
}

bool ConsoleWindow::eventFilter(QObject *watched, QEvent *event)
{
    if (event->type() == QEvent::KeyPress || event->type() == QEvent::KeyRelease) {
        auto *key = static_cast<QKeyEvent *>(event);
        // Keyboard jog only while the console window (not a text field) has the focus.
        QWidget *focus = QApplication::focusWidget();
        const bool textEntry = focus && (focus->inherits("QLineEdit") || focus->inherits("QAbstractSpinBox"));
        if (!textEntry && m_window->isActiveWindow() && !m_window->technicianShown()) {
            if (event->type() == QEvent::KeyPress && !key->isAutoRepeat()) {
                if (key->key() == Qt::Key_Plus || key->key() == Qt::Key_Minus) {
                    const double step = key->key() == Qt::Key_Plus ? 0.05 : -0.05;
                    m_controls->setMotionScale(std::clamp(m_controls->scaleSlider()->value() / 100.0 + step, 0.05, 1.0));
                    return true;
                }
                if (m_system.keyboard()->keyPressed(key->key()))
                    return true;
            } else if (event->type() == QEvent::KeyRelease && !key->isAutoRepeat()) {
                if (m_system.keyboard()->keyReleased(key->key()))
                    return true;
            } else if (key->isAutoRepeat() && drivers::KeyboardJogInput::actionForKey(key->key())) {
                return true;
            }
        }
    }
    if (event->type() == QEvent::ApplicationDeactivate)
        m_system.keyboard()->releaseAll(); // a lost focus must never leave a jog key held
    return QObject::eventFilter(watched, event);
}

} // namespace sc::app
