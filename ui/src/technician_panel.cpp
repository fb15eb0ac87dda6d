#include "sc/ui/technician_panel.h"

#include "technician/repolish.h"
#include "sc/ui/joint_plot.h"
#include "sc/ui/page_navigator.h"
#include "sc/ui/technician/calibration_page.h"
#include "sc/ui/technician/diagnostics_page.h"
#include "sc/ui/technician/event_log_page.h"
#include "sc/ui/technician/homing_page.h"
#include "sc/ui/technician/pin_pages.h"

#include <QCoreApplication>
#include <QHBoxLayout>
#include <QHideEvent>
#include <QJsonObject>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QPointer>
#include <QPushButton>
#include <QStackedWidget>
#include <QTimer>
#include <QVBoxLayout>

namespace sc::ui {

namespace {

/// Additions to the console style sheet for this screen's editors, tables and lamps.
QString panelStyleSheet()
{
    return QStringLiteral(R"(
QLineEdit, QAbstractSpinBox, QComboBox { background: #0b1014; border: 2px solid #3c6683; border-radius: 4px;
                                         padding: 4px 6px; min-height: 32px; }
QLineEdit:focus, QAbstractSpinBox:focus, QComboBox:focus { border-color: #ffd54f; }
QAbstractSpinBox[invalid="true"] { border-color: #ff5252; background: #4a1414; color: #ffcdd2; }
QLineEdit#pinEdit { font-size: 28pt; letter-spacing: 6px; min-width: 320px; }
QTabBar::tab { background: #18222b; border: 1px solid #2c3a46; padding: 8px 18px; min-height: 30px; }
QTabBar::tab:selected { background: #26435a; border-color: #ffd54f; }
QGroupBox { border: 1px solid #2c3a46; border-radius: 6px; margin-top: 20px; padding: 10px 6px 6px 6px;
            font-weight: bold; color: #9fb3c4; }
QGroupBox::title { subcontrol-origin: margin; left: 10px; padding: 0 4px; }
QTableWidget, QTableView, QListWidget { background: #0b1014; gridline-color: #2c3a46; font-size: 12pt;
                            alternate-background-color: #131b22; }
QTableView#eventTable { font-family: "DejaVu Sans Mono"; font-size: 11pt; }
QHeaderView::section { background: #18222b; color: #9fb3c4; border: 1px solid #2c3a46; padding: 4px;
                       font-size: 12pt; font-weight: bold; }
QLabel[lamp="true"] { border-radius: 6px; padding: 4px 8px; font-size: 12pt; font-weight: bold;
                      min-width: 64px; qproperty-alignment: AlignCenter; }
QLabel[lampState="off"] { background: #1c2630; color: #8a98a4; border: 2px solid #2c3a46; }
QLabel[lampState="green"] { background: #1b5e20; color: #ffffff; border: 2px solid #66bb6a; }
QLabel[lampState="amber"] { background: #8a5a00; color: #ffffff; border: 2px solid #ffca28; }
QLabel[lampState="red"] { background: #8e0000; color: #ffffff; border: 2px solid #ff8a80; }
QLabel#pinMessage[error="true"], QLabel#calibrationMessage[error="true"], QLabel#changePinMessage[error="true"] { color: #ff8a80; font-weight: bold; }
QLabel#calibrationMessage[error="false"] { color: #a5d6a7; }
)");
}

/// "45 seconds", "1 second", "5 min 0 s", "2 h 0 min".
QString describeDuration(int seconds)
{
    if (seconds >= 3600)
        return QCoreApplication::translate("TechnicianPanel", "%1 h %2 min").arg(seconds / 3600).arg(seconds % 3600 / 60);
    if (seconds >= 120)
        return QCoreApplication::translate("TechnicianPanel", "%1 min %2 s").arg(seconds / 60).arg(seconds % 60);
    return seconds == 1 ? QCoreApplication::translate("TechnicianPanel", "1 second")
                        : QCoreApplication::translate("TechnicianPanel", "%1 seconds").arg(seconds);
}

} // namespace

TechnicianPanel::TechnicianPanel(drivers::EventLog *log, QWidget *parent)
    : QWidget(parent), m_log(log), m_clock([] { return Clock::now(); })
{
    setObjectName(QStringLiteral("technicianPanel"));
    setStyleSheet(panelStyleSheet());
    m_access.setSettings(drivers::ConfigStore::defaults().technician);
    m_pinPool.setMaxThreadCount(1);

    auto *layout = new QVBoxLayout(this);
    layout->setContentsMargins(8, 8, 8, 8);
    m_stack = new QStackedWidget(this);
    layout->addWidget(m_stack);
    m_pinPage = new PinPage(m_stack);
    m_stack->addWidget(m_pinPage);
    m_unlockedPage = buildUnlockedPage();
    m_stack->addWidget(m_unlockedPage);
    m_changePinPage = new ChangePinPage(m_stack);
    m_stack->addWidget(m_changePinPage);
    m_stack->setCurrentWidget(m_pinPage);

    connect(m_pinPage, &PinPage::submitted, this, &TechnicianPanel::startPinCheck);
    connect(m_changePinPage, &ChangePinPage::submitted, this, &TechnicianPanel::startPinChange);
    connect(m_changePinPage, &ChangePinPage::cancelled, this,
            [this] { m_stack->setCurrentWidget(m_unlocked ? m_unlockedPage : static_cast<QWidget *>(m_pinPage)); });
    m_lockTimer = new QTimer(this);
    m_lockTimer->setInterval(500);
    connect(m_lockTimer, &QTimer::timeout, this, &TechnicianPanel::updatePinMessage);
    m_refreshTimer = new QTimer(this);
    m_refreshTimer->setInterval(100); // the visible page at 10 Hz
    connect(m_refreshTimer, &QTimer::timeout, this, &TechnicianPanel::refreshVisiblePage);
}

TechnicianPanel::~TechnicianPanel()
{
    m_pinPool.waitForDone(); // a running check uses m_access
}

QWidget *TechnicianPanel::buildUnlockedPage()
{
    auto *page = new QWidget(m_stack);
    auto *unlockedLayout = new QVBoxLayout(page);
    unlockedLayout->setContentsMargins(0, 0, 0, 0);
    auto *header = new QHBoxLayout;
    auto *title = new QLabel(tr("Technician"), page);
    title->setProperty("role", QStringLiteral("heading"));
    header->addWidget(title);
    header->addStretch();
    m_changePinButton = new QPushButton(tr("Change &PIN…"), page);
    m_changePinButton->setObjectName(QStringLiteral("changePinButton"));
    header->addWidget(m_changePinButton);
    m_logoutButton = new QPushButton(tr("Log &out"), page);
    m_logoutButton->setObjectName(QStringLiteral("logoutButton"));
    header->addWidget(m_logoutButton);
    unlockedLayout->addLayout(header);

    m_pages = new PageNavigator(page);
    m_pages->setObjectName(QStringLiteral("technicianPages"));
    m_homingPage = new HomingPage(this);
    m_calibrationPage = new CalibrationPage(m_log, this);
    m_diagnosticsPage = new DiagnosticsPage(this);
    m_plot = new JointPlot(this);
    m_plot->setObjectName(QStringLiteral("plotsPage"));
    m_logPage = new EventLogPage(m_log, this);
    m_pages->addPage(m_homingPage, tr("&Homing"));
    m_pages->addPage(m_calibrationPage, tr("&Calibration"));
    m_pages->addPage(m_diagnosticsPage, tr("&Diagnostics"));
    m_pages->addPage(m_plot, tr("&Plots"));
    m_pages->addPage(m_logPage, tr("&Event log"));
    unlockedLayout->addWidget(m_pages, 1);

    connect(m_homingPage, &HomingPage::homeRequested, this, &TechnicianPanel::homeRequested);
    connect(m_calibrationPage, &CalibrationPage::applyToPlcRequested, this, &TechnicianPanel::applyToPlcRequested);
    connect(m_calibrationPage, &CalibrationPage::configSaved, this, &TechnicianPanel::configSaved);
    connect(m_logoutButton, &QPushButton::clicked, this, &TechnicianPanel::logout);
    connect(m_changePinButton, &QPushButton::clicked, this, &TechnicianPanel::showChangePin);
    connect(m_pages, &PageNavigator::currentChanged, this, [this] { refreshVisiblePage(); });
    return page;
}

// ---------------------------------------------------------------- PIN

void TechnicianPanel::setAuth(const drivers::TechnicianSettings &settings, const QString &statePath)
{
    logout();
    m_pinPool.waitForDone();
    setChecking(false);
    m_access = drivers::TechnicianAccess(settings, statePath);
    m_lockTimer->stop();
    m_pinPage->showMessage(QString(), false);
    const QString warning = m_access.load(m_clock());
    if (!warning.isEmpty()) {
        m_pinPage->showMessage(warning, true);
        if (m_log)
            m_log->log(drivers::EventKind::Fault, QStringLiteral("technician"), warning);
    }
    if (m_access.secondsLocked(m_clock()) > 0)
        m_lockTimer->start();
}

void TechnicianPanel::setClock(std::function<Clock::time_point()> clock)
{
    m_clock = clock ? std::move(clock) : [] { return Clock::now(); };
}

void TechnicianPanel::updatePinMessage()
{
    const int left = m_access.secondsLocked(m_clock());
    const bool error = m_pinPage->message()->property("error").toBool();
    if (left > 0) {
        m_pinPage->showMessage(tr("Too many wrong entries: locked for %1.").arg(describeDuration(left)), error);
    } else {
        m_lockTimer->stop();
        m_pinPage->showMessage(tr("You may try again."), error);
    }
}

void TechnicianPanel::setChecking(bool checking)
{
    m_checking = checking;
    m_pinPage->setBusy(checking);
    m_changePinPage->setBusy(checking);
}

void TechnicianPanel::logPinOutcome(const drivers::TechnicianAccess::Outcome &outcome, const QString &what)
{
    if (!m_log)
        return;
    using R = drivers::TechnicianAccess::Result;
    // Never the PIN itself: only what happened and what is left.
    switch (outcome.result) {
    case R::Accepted: break;
    case R::Wrong:
        m_log->log(drivers::EventKind::Operator, QStringLiteral("technician"),
                   QStringLiteral("wrong technician PIN (%1)").arg(what),
                   QJsonObject{{QStringLiteral("attempts_left"), outcome.attemptsLeft}});
        break;
    case R::Locked:
        if (outcome.lockedNow)
            m_log->log(drivers::EventKind::Operator, QStringLiteral("technician"),
                       QStringLiteral("wrong technician PIN (%1): technician access locked out for %2 s")
                           .arg(what).arg(outcome.secondsLeft),
                       QJsonObject{{QStringLiteral("seconds"), outcome.secondsLeft},
                                   {QStringLiteral("lockouts"), m_access.lockouts()}});
        else
            m_log->log(drivers::EventKind::Operator, QStringLiteral("technician"),
                       QStringLiteral("technician PIN entry refused: locked out for %1 s more").arg(outcome.secondsLeft));
        break;
    case R::NotConfigured:
        m_log->log(drivers::EventKind::Operator, QStringLiteral("technician"),
                   QStringLiteral("technician PIN entry refused: no PIN is configured"));
        break;
    }
    if (!m_access.persistError().isEmpty())
        m_log->log(drivers::EventKind::Fault, QStringLiteral("technician"),
                   QStringLiteral("technician lock-out state not saved: %1").arg(m_access.persistError()));
}

void TechnicianPanel::submitPin()
{
    m_pinPage->submit();
}

void TechnicianPanel::startPinCheck(const QString &pin)
{
    if (m_checking)
        return;
    setChecking(true);
    // The Argon2id check takes about a second and 256 MiB: never on the GUI thread, which must
    // keep the E-stop button and the camera live. The panel waits for it (one check at a time).
    QPointer<TechnicianPanel> self(this);
    auto *access = &m_access;
    const auto now = m_clock();
    m_pinPool.start([self, access, pin, now] {
        const auto outcome = access->verify(pin, now);
        QMetaObject::invokeMethod(qApp, [self, outcome] {
            if (self)
                self->finishPinCheck(outcome);
        }, Qt::QueuedConnection);
    });
}

void TechnicianPanel::finishPinCheck(const drivers::TechnicianAccess::Outcome &outcome)
{
    setChecking(false);
    using R = drivers::TechnicianAccess::Result;
    logPinOutcome(outcome, tr("login"));
    switch (outcome.result) {
    case R::Accepted:
        m_unlocked = true;
        m_pinPage->showMessage(QString(), false);
        m_stack->setCurrentWidget(m_unlockedPage);
        m_pages->setCurrentIndex(0);
        m_pages->list()->setFocus();
        m_refreshTimer->start();
        refreshVisiblePage();
        if (m_log)
            m_log->log(drivers::EventKind::Operator, QStringLiteral("technician"), QStringLiteral("technician logged in"),
                       QJsonObject{{QStringLiteral("default_pin"), m_access.usesDefaultPin()}});
        emit unlockedChanged(true);
        break;
    case R::Wrong:
        m_pinPage->showMessage(tr("Wrong PIN: %1 %2 left before a lock-out.")
                                   .arg(outcome.attemptsLeft)
                                   .arg(outcome.attemptsLeft == 1 ? tr("attempt") : tr("attempts")),
                               true);
        break;
    case R::Locked:
        m_pinPage->showMessage(tr("Too many wrong entries: locked for %1.").arg(describeDuration(outcome.secondsLeft)), true);
        if (!m_lockTimer->isActive())
            m_lockTimer->start();
        break;
    case R::NotConfigured:
        m_pinPage->showMessage(tr("No technician PIN is configured: the screen stays locked. Set one with "
                                  "surgeon-console --config FILE --set-pin."),
                               true);
        break;
    }
    emit pinChecked(outcome);
}

void TechnicianPanel::showChangePin()
{
    if (!m_unlocked)
        return;
    m_changePinPage->reset(m_calibrationPage->configPath().isEmpty()
                               ? tr("The console runs on the built-in configuration: start it with --config FILE to change the PIN.")
                               : QString());
    m_stack->setCurrentWidget(m_changePinPage);
    m_changePinPage->edit(0)->setFocus();
}

void TechnicianPanel::submitPinChange()
{
    m_changePinPage->submit();
}

void TechnicianPanel::startPinChange(const QString &oldPin, const QString &newPin, const QString &repeat)
{
    if (m_checking || !m_unlocked)
        return;
    if (m_calibrationPage->configPath().isEmpty()) {
        finishPinChange({false, tr("no configuration file: start the console with --config FILE to change the PIN"), {}, {}});
        return;
    }
    setChecking(true);
    QPointer<TechnicianPanel> self(this);
    auto *access = &m_access;
    const auto now = m_clock();
    const drivers::PinCost cost = m_pinCost;
    m_pinPool.start([self, access, oldPin, newPin, repeat, now, cost] {
        const auto change = access->changePin(oldPin, newPin, repeat, now, cost);
        QMetaObject::invokeMethod(qApp, [self, change] {
            if (self)
                self->finishPinChange(change);
        }, Qt::QueuedConnection);
    });
}

void TechnicianPanel::failPinChange(const QString &why)
{
    m_changePinPage->showMessage(tr("PIN not changed: %1.").arg(why), true);
    if (m_log)
        m_log->log(drivers::EventKind::Operator, QStringLiteral("technician"), QStringLiteral("technician PIN not changed: %1").arg(why));
    emit pinChangeFinished(false, why);
}

void TechnicianPanel::finishPinChange(const drivers::TechnicianAccess::PinChange &change)
{
    setChecking(false);
    m_pinPage->showMessage(QString(), false);
    if (change.check.result != drivers::TechnicianAccess::Result::Accepted)
        logPinOutcome(change.check, tr("PIN change"));
    if (!change.ok) {
        failPinChange(change.reason);
        if (change.check.result == drivers::TechnicianAccess::Result::Locked) {
            // Locked out by wrong current PINs: back to the PIN page, which counts down.
            logout();
            m_pinPage->showMessage(tr("Too many wrong entries: locked for %1.").arg(describeDuration(change.check.secondsLeft)), true);
            m_lockTimer->start();
        }
        return;
    }
    const QString path = m_calibrationPage->configPath();
    drivers::Config next = m_calibrationPage->config();
    next.technician.pinHash = change.newHash;
    next.revision += 1;
    if (const auto error = drivers::ConfigStore::save(path, next)) {
        failPinChange(error->message());
        return;
    }
    m_access.setSettings(next.technician);
    m_calibrationPage->setConfig(next, path); // the page shows the new revision (edits discarded)
    m_changePinPage->showMessage(tr("PIN changed and saved (revision %1).").arg(next.revision), false);
    if (m_log)
        m_log->log(drivers::EventKind::Config, QStringLiteral("technician"), QStringLiteral("technician PIN changed"),
                   QJsonObject{{QStringLiteral("revision"), next.revision}, {QStringLiteral("path"), path}});
    emit configSaved(next);
    emit pinChangeFinished(true, QString());
    m_stack->setCurrentWidget(m_unlockedPage);
}

void TechnicianPanel::logout()
{
    const bool was = m_unlocked;
    m_unlocked = false;
    m_refreshTimer->stop();
    m_stack->setCurrentWidget(m_pinPage);
    m_pinPage->clear();
    m_changePinPage->clear();
    if (was) {
        if (m_log)
            m_log->log(drivers::EventKind::Operator, QStringLiteral("technician"), QStringLiteral("technician logged out"));
        emit unlockedChanged(false);
    }
}

void TechnicianPanel::hideEvent(QHideEvent *event)
{
    QWidget::hideEvent(event);
    if (!event->spontaneous()) // minimising the window is not leaving the screen
        logout();
}

// ---------------------------------------------------------------- Configuration and snapshots

void TechnicianPanel::setConfig(const drivers::Config &config, const QString &path)
{
    m_calibrationPage->setConfig(config, path);
}

drivers::Config TechnicianPanel::config() const
{
    return m_calibrationPage->config();
}

void TechnicianPanel::updateSnapshot(const drivers::ControlSnapshot &snapshot)
{
    m_snapshot = snapshot;
    m_homingPage->track(snapshot);
    m_plot->append(snapshot); // cheap: ≤ 30 Hz into a ring buffer, drawn only while visible
}

void TechnicianPanel::refreshVisiblePage()
{
    if (!m_unlocked)
        return;
    QWidget *page = m_pages->currentWidget();
    if (page == m_homingPage)
        m_homingPage->refresh(m_snapshot);
    else if (page == m_diagnosticsPage)
        m_diagnosticsPage->refresh(m_snapshot);
}

} // namespace sc::ui
