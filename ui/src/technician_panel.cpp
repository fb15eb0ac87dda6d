#include "sc/ui/technician_panel.h"

#include "sc/drivers/config_schema.h"
#include "sc/drivers/pico_codec.h"
#include "sc/drivers/plc_icd.h"
#include "sc/ui/joint_plot.h"
#include "sc/ui/page_navigator.h"
#include "sc/ui/technician/diagnostics_page.h"
#include "sc/ui/technician/event_log_page.h"
#include "sc/ui/technician/homing_page.h"

#include <QComboBox>
#include <QCoreApplication>
#include <QDateTime>
#include <QDoubleSpinBox>
#include <QFileInfo>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QHideEvent>
#include <QJsonObject>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QPushButton>
#include <QRegularExpressionValidator>
#include <QScrollArea>
#include <QSpinBox>
#include <QStackedWidget>
#include <QTableWidget>
#include <QThreadPool>
#include <QTimer>
#include <QPointer>
#include <QVBoxLayout>

#include <cmath>
#include <numbers>

namespace sc::ui {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0; ///< rad per degree
constexpr double kMm = 1e-3;                      ///< m per mm
const char *const kAxisNames[3] = {"q1", "q2", "q3"};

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

void repolish(QWidget *w)
{
    w->style()->unpolish(w);
    w->style()->polish(w);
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
    : QWidget(parent), m_log(log), m_clock([] { return Clock::now(); }), m_config(drivers::ConfigStore::defaults())
{
    setObjectName(QStringLiteral("technicianPanel"));
    setStyleSheet(panelStyleSheet());
    m_access.setSettings(m_config.technician);

    auto *layout = new QVBoxLayout(this);
    layout->setContentsMargins(8, 8, 8, 8);
    m_pinPool.setMaxThreadCount(1);
    m_stack = new QStackedWidget(this);
    layout->addWidget(m_stack);

    m_pinPage = buildPinPage();
    m_stack->addWidget(m_pinPage);

    m_unlockedPage = new QWidget(m_stack);
    auto *unlockedLayout = new QVBoxLayout(m_unlockedPage);
    unlockedLayout->setContentsMargins(0, 0, 0, 0);
    auto *header = new QHBoxLayout;
    auto *title = new QLabel(tr("Technician"), m_unlockedPage);
    title->setProperty("role", QStringLiteral("heading"));
    header->addWidget(title);
    header->addStretch();
    m_changePinButton = new QPushButton(tr("Change &PIN…"), m_unlockedPage);
    m_changePinButton->setObjectName(QStringLiteral("changePinButton"));
    header->addWidget(m_changePinButton);
    m_logoutButton = new QPushButton(tr("Log &out"), m_unlockedPage);
    m_logoutButton->setObjectName(QStringLiteral("logoutButton"));
    header->addWidget(m_logoutButton);
    unlockedLayout->addLayout(header);
    m_pages = new PageNavigator(m_unlockedPage);
    m_pages->setObjectName(QStringLiteral("technicianPages"));
    m_homingPage = new HomingPage(this);
    connect(m_homingPage, &HomingPage::homeRequested, this, &TechnicianPanel::homeRequested);
    m_calibrationPage = buildCalibrationPage();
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
    m_stack->addWidget(m_unlockedPage);
    m_changePinPage = buildChangePinPage();
    m_stack->addWidget(m_changePinPage);
    m_stack->setCurrentWidget(m_pinPage);

    connect(m_logoutButton, &QPushButton::clicked, this, &TechnicianPanel::logout);
    connect(m_changePinButton, &QPushButton::clicked, this, &TechnicianPanel::showChangePin);
    connect(m_pages, &PageNavigator::currentChanged, this, [this] { refreshVisiblePage(); });

    m_refreshTimer = new QTimer(this);
    m_refreshTimer->setInterval(100); // the visible page at 10 Hz
    connect(m_refreshTimer, &QTimer::timeout, this, &TechnicianPanel::refreshVisiblePage);

    loadFields(m_config);
}

TechnicianPanel::~TechnicianPanel()
{
    m_pinPool.waitForDone(); // a running check uses m_access
}

// ---------------------------------------------------------------- PIN

QWidget *TechnicianPanel::buildPinPage()
{
    auto *page = new QWidget(this);
    page->setObjectName(QStringLiteral("technicianPinPage"));
    auto *outer = new QVBoxLayout(page);
    outer->addStretch(1);
    auto *heading = new QLabel(tr("Technician access"), page);
    heading->setProperty("role", QStringLiteral("heading"));
    heading->setAlignment(Qt::AlignCenter);
    outer->addWidget(heading);
    auto *label = new QLabel(tr("Enter the technician &PIN and press Enter:"), page);
    label->setAlignment(Qt::AlignCenter);
    outer->addWidget(label);

    auto *row = new QHBoxLayout;
    row->addStretch(1);
    m_pinEdit = new QLineEdit(page);
    m_pinEdit->setObjectName(QStringLiteral("pinEdit"));
    m_pinEdit->setEchoMode(QLineEdit::Password);
    m_pinEdit->setMaxLength(12);
    m_pinEdit->setAlignment(Qt::AlignCenter);
    m_pinEdit->setValidator(new QRegularExpressionValidator(QRegularExpression(QStringLiteral("[0-9]{0,12}")), m_pinEdit));
    m_pinEdit->setInputMethodHints(Qt::ImhDigitsOnly | Qt::ImhSensitiveData | Qt::ImhNoPredictiveText);
    m_pinEdit->setAccessibleName(tr("Technician PIN"));
    label->setBuddy(m_pinEdit);
    row->addWidget(m_pinEdit);
    m_unlockButton = new QPushButton(tr("&Unlock"), page);
    m_unlockButton->setObjectName(QStringLiteral("unlockButton"));
    row->addWidget(m_unlockButton);
    row->addStretch(1);
    outer->addLayout(row);

    m_pinMessage = new QLabel(page);
    m_pinMessage->setObjectName(QStringLiteral("pinMessage"));
    m_pinMessage->setAlignment(Qt::AlignCenter);
    m_pinMessage->setWordWrap(true);
    m_pinMessage->setProperty("error", false);
    outer->addWidget(m_pinMessage);
    outer->addStretch(2);

    connect(m_pinEdit, &QLineEdit::returnPressed, this, [this] { submitPin(); });
    connect(m_unlockButton, &QPushButton::clicked, this, [this] { submitPin(); });

    m_lockTimer = new QTimer(this);
    m_lockTimer->setInterval(500);
    connect(m_lockTimer, &QTimer::timeout, this, &TechnicianPanel::updatePinMessage);
    return page;
}

void TechnicianPanel::setAuth(const drivers::TechnicianSettings &settings, const QString &statePath)
{
    logout();
    m_pinPool.waitForDone();
    m_checking = false;
    setChecking(false);
    m_access = drivers::TechnicianAccess(settings, statePath);
    m_lockTimer->stop();
    m_pinMessage->clear();
    const QString warning = m_access.load(m_clock());
    if (!warning.isEmpty()) {
        m_pinMessage->setProperty("error", true);
        m_pinMessage->setText(warning);
        repolish(m_pinMessage);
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
    if (left > 0) {
        m_pinMessage->setText(tr("Too many wrong entries: locked for %1.").arg(describeDuration(left)));
    } else {
        m_lockTimer->stop();
        m_pinMessage->setText(tr("You may try again."));
    }
}

void TechnicianPanel::setChecking(bool checking)
{
    m_checking = checking;
    for (QWidget *w : {static_cast<QWidget *>(m_pinEdit), static_cast<QWidget *>(m_unlockButton),
                       static_cast<QWidget *>(m_changePinOk)})
        w->setEnabled(!checking);
    for (QLineEdit *e : m_changePinEdits)
        e->setEnabled(!checking);
    if (checking) {
        m_pinMessage->setProperty("error", false);
        m_pinMessage->setText(tr("Checking the PIN…"));
        repolish(m_pinMessage);
    }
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
    if (m_checking)
        return;
    const QString pin = m_pinEdit->text();
    m_pinEdit->clear();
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
    auto showError = [this](const QString &text) {
        m_pinMessage->setProperty("error", true);
        m_pinMessage->setText(text);
        repolish(m_pinMessage);
    };
    using R = drivers::TechnicianAccess::Result;
    logPinOutcome(outcome, tr("login"));
    switch (outcome.result) {
    case R::Accepted:
        m_unlocked = true;
        m_pinMessage->setProperty("error", false);
        m_pinMessage->clear();
        repolish(m_pinMessage);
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
        showError(tr("Wrong PIN: %1 %2 left before a lock-out.").arg(outcome.attemptsLeft).arg(outcome.attemptsLeft == 1 ? tr("attempt") : tr("attempts")));
        break;
    case R::Locked:
        showError(tr("Too many wrong entries: locked for %1.").arg(describeDuration(outcome.secondsLeft)));
        if (!m_lockTimer->isActive())
            m_lockTimer->start();
        break;
    case R::NotConfigured:
        showError(tr("No technician PIN is configured: the screen stays locked. Set one with "
                     "surgeon-console --config FILE --set-pin."));
        break;
    }
    emit pinChecked(outcome);
}

QWidget *TechnicianPanel::buildChangePinPage()
{
    auto *page = new QWidget(this);
    page->setObjectName(QStringLiteral("changePinPage"));
    auto *outer = new QVBoxLayout(page);
    outer->addStretch(1);
    auto *heading = new QLabel(tr("Change the technician PIN"), page);
    heading->setProperty("role", QStringLiteral("heading"));
    heading->setAlignment(Qt::AlignCenter);
    outer->addWidget(heading);
    auto *hint = new QLabel(tr("%1 to %2 digits; not the default PIN. The new PIN is saved in the configuration file.")
                                .arg(drivers::PinPolicy::kMinDigits).arg(drivers::PinPolicy::kMaxDigits), page);
    hint->setAlignment(Qt::AlignCenter);
    hint->setWordWrap(true);
    outer->addWidget(hint);
    auto *grid = new QGridLayout;
    const char *names[] = {"currentPinEdit", "newPinEdit", "repeatPinEdit"};
    const QString labels[] = {tr("&Current PIN:"), tr("&New PIN:"), tr("New PIN &again:")};
    for (int i = 0; i < 3; ++i) {
        auto *label = new QLabel(labels[i], page);
        auto *edit = new QLineEdit(page);
        edit->setObjectName(QLatin1String(names[i]));
        edit->setEchoMode(QLineEdit::Password);
        edit->setMaxLength(drivers::PinPolicy::kMaxDigits);
        edit->setValidator(new QRegularExpressionValidator(
            QRegularExpression(QStringLiteral("[0-9]{0,%1}").arg(drivers::PinPolicy::kMaxDigits)), edit));
        edit->setInputMethodHints(Qt::ImhDigitsOnly | Qt::ImhSensitiveData | Qt::ImhNoPredictiveText);
        edit->setAccessibleName(labels[i]);
        edit->setMinimumWidth(240);
        label->setBuddy(edit);
        grid->addWidget(label, i, 0, Qt::AlignRight);
        grid->addWidget(edit, i, 1);
        m_changePinEdits[static_cast<std::size_t>(i)] = edit;
        connect(edit, &QLineEdit::returnPressed, this, [this, i] {
            if (i < 2)
                m_changePinEdits[static_cast<std::size_t>(i + 1)]->setFocus();
            else
                submitPinChange();
        });
    }
    auto *row = new QHBoxLayout;
    row->addStretch(1);
    row->addLayout(grid);
    row->addStretch(1);
    outer->addLayout(row);
    auto *buttons = new QHBoxLayout;
    buttons->addStretch(1);
    m_changePinOk = new QPushButton(tr("Change PIN"), page);
    m_changePinOk->setObjectName(QStringLiteral("changePinOkButton"));
    m_changePinCancel = new QPushButton(tr("Cancel"), page);
    m_changePinCancel->setObjectName(QStringLiteral("changePinCancelButton"));
    buttons->addWidget(m_changePinOk);
    buttons->addWidget(m_changePinCancel);
    buttons->addStretch(1);
    outer->addLayout(buttons);
    m_changePinMessage = new QLabel(page);
    m_changePinMessage->setObjectName(QStringLiteral("changePinMessage"));
    m_changePinMessage->setAlignment(Qt::AlignCenter);
    m_changePinMessage->setWordWrap(true);
    outer->addWidget(m_changePinMessage);
    outer->addStretch(2);
    connect(m_changePinOk, &QPushButton::clicked, this, &TechnicianPanel::submitPinChange);
    connect(m_changePinCancel, &QPushButton::clicked, this, [this] {
        if (m_checking)
            return;
        for (QLineEdit *e : m_changePinEdits)
            e->clear();
        m_stack->setCurrentWidget(m_unlocked ? m_unlockedPage : m_pinPage);
    });
    return page;
}

void TechnicianPanel::showChangePin()
{
    if (!m_unlocked)
        return;
    for (QLineEdit *e : m_changePinEdits)
        e->clear();
    m_changePinMessage->setProperty("error", false);
    m_changePinMessage->setText(m_configPath.isEmpty()
                                    ? tr("The console runs on the built-in configuration: start it with --config FILE to change the PIN.")
                                    : QString());
    repolish(m_changePinMessage);
    m_stack->setCurrentWidget(m_changePinPage);
    m_changePinEdits[0]->setFocus();
}

void TechnicianPanel::submitPinChange()
{
    if (m_checking || !m_unlocked)
        return;
    const QString oldPin = m_changePinEdits[0]->text();
    const QString newPin = m_changePinEdits[1]->text();
    const QString repeat = m_changePinEdits[2]->text();
    for (QLineEdit *e : m_changePinEdits)
        e->clear();
    if (m_configPath.isEmpty()) {
        finishPinChange({false, tr("no configuration file: start the console with --config FILE to change the PIN"), {}, {}});
        return;
    }
    setChecking(true);
    m_changePinMessage->setProperty("error", false);
    m_changePinMessage->setText(tr("Checking and hashing…"));
    repolish(m_changePinMessage);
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

void TechnicianPanel::finishPinChange(const drivers::TechnicianAccess::PinChange &change)
{
    setChecking(false);
    m_pinMessage->clear();
    auto fail = [this](const QString &why) {
        m_changePinMessage->setProperty("error", true);
        m_changePinMessage->setText(tr("PIN not changed: %1.").arg(why));
        repolish(m_changePinMessage);
        if (m_log)
            m_log->log(drivers::EventKind::Operator, QStringLiteral("technician"),
                       QStringLiteral("technician PIN not changed: %1").arg(why));
        emit pinChangeFinished(false, why);
    };
    if (change.check.result != drivers::TechnicianAccess::Result::Accepted)
        logPinOutcome(change.check, tr("PIN change"));
    if (!change.ok) {
        fail(change.reason);
        if (change.check.result == drivers::TechnicianAccess::Result::Locked) {
            // Locked out by wrong current PINs: back to the PIN page, which counts down.
            logout();
            m_pinMessage->setProperty("error", true);
            m_pinMessage->setText(tr("Too many wrong entries: locked for %1.").arg(describeDuration(change.check.secondsLeft)));
            repolish(m_pinMessage);
            m_lockTimer->start();
        }
        return;
    }
    drivers::Config next = m_config;
    next.technician.pinHash = change.newHash;
    next.revision = m_config.revision + 1;
    if (const auto error = drivers::ConfigStore::save(m_configPath, next)) {
        fail(error->message());
        return;
    }
    m_config = next;
    m_access.setSettings(next.technician);
    m_changePinMessage->setProperty("error", false);
    m_changePinMessage->setText(tr("PIN changed and saved (revision %1).").arg(next.revision));
    repolish(m_changePinMessage);
    loadFields(m_config);
    if (m_log)
        m_log->log(drivers::EventKind::Config, QStringLiteral("technician"), QStringLiteral("technician PIN changed"),
                   QJsonObject{{QStringLiteral("revision"), next.revision}, {QStringLiteral("path"), m_configPath}});
    emit configSaved(m_config);
    emit pinChangeFinished(true, QString());
    m_stack->setCurrentWidget(m_unlockedPage);
}

void TechnicianPanel::logout()
{
    const bool was = m_unlocked;
    m_unlocked = false;
    m_refreshTimer->stop();
    m_stack->setCurrentWidget(m_pinPage);
    m_pinEdit->clear();
    for (QLineEdit *e : m_changePinEdits)
        if (e)
            e->clear();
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

// ---------------------------------------------------------------- Homing

// ---------------------------------------------------------------- Calibration

QDoubleSpinBox *TechnicianPanel::addField(const QString &key, double min, double max, int decimals, const QString &suffix)
{
    auto *box = new QDoubleSpinBox;
    box->setObjectName(key);
    box->setRange(min, max);
    box->setDecimals(decimals);
    box->setSuffix(QLatin1Char(' ') + suffix);
    box->setAccessibleName(key);
    box->setToolTip(key);
    box->setMinimumWidth(150);
    box->setProperty("invalid", false);
    m_fields.insert(key, box);
    m_fieldOrder << key;
    connect(box, &QDoubleSpinBox::valueChanged, this, [this] {
        if (!m_loadingFields)
            validateEdits();
    });
    return box;
}

QWidget *TechnicianPanel::buildCalibrationPage()
{
    auto *page = new QWidget(this);
    page->setObjectName(QStringLiteral("calibrationPage"));
    auto *layout = new QVBoxLayout(page);
    auto *scroll = new QScrollArea(page);
    scroll->setWidgetResizable(true);
    scroll->setFrameShape(QFrame::NoFrame);
    auto *content = new QWidget(scroll);
    auto *contentLayout = new QVBoxLayout(content);

    auto *geometry = new QGroupBox(tr("Geometry"), content);
    auto *g = new QGridLayout(geometry);
    g->addWidget(new QLabel(tr("RCM x / y / z"), geometry), 0, 0);
    for (int i = 0; i < 3; ++i) {
        auto *f = addField(QStringLiteral("robot.rcm_mm[%1]").arg(i), -10000.0, 10000.0, 3, QStringLiteral("mm"));
        f->setParent(geometry);
        g->addWidget(f, 0, i + 1);
    }
    g->addWidget(new QLabel(tr("Tool offset m: endoscope / instrument"), geometry), 1, 0);
    auto *endo = addField(QStringLiteral("robot.tools.endoscope.offset_m_mm"), 0.0, 2000.0, 3, QStringLiteral("mm"));
    auto *inst = addField(QStringLiteral("robot.tools.instrument.offset_m_mm"), 0.0, 2000.0, 3, QStringLiteral("mm"));
    g->addWidget(endo, 1, 1);
    g->addWidget(inst, 1, 2);
    g->addWidget(new QLabel(tr("PLC watchdog"), geometry), 2, 0);
    m_watchdog = new QSpinBox(geometry);
    m_watchdog->setObjectName(QStringLiteral("plc.watchdog_ms"));
    m_watchdog->setRange(0, 5000); // the configuration check refuses what is outside 50..1000
    m_watchdog->setSuffix(QStringLiteral(" ms"));
    m_watchdog->setAccessibleName(QStringLiteral("plc.watchdog_ms"));
    m_watchdog->setProperty("invalid", false);
    m_fields.insert(QStringLiteral("plc.watchdog_ms"), m_watchdog);
    m_fieldOrder << QStringLiteral("plc.watchdog_ms");
    connect(m_watchdog, &QSpinBox::valueChanged, this, [this] {
        if (!m_loadingFields)
            validateEdits();
    });
    g->addWidget(m_watchdog, 2, 1);
    g->setColumnStretch(4, 1);
    contentLayout->addWidget(geometry);

    auto *joints = new QGroupBox(tr("Joints (q1 in degrees, q2 and q3 in mm, as in the configuration file)"), content);
    auto *j = new QGridLayout(joints);
    // The rows come from the configuration's schema (config_schema.h): the same keys, units and
    // order as the file.
    const std::span<const drivers::JointFieldSpec> fields = drivers::jointFields();
    for (int i = 0; i < 3; ++i) {
        auto *head = new QLabel(QString::fromLatin1(kAxisNames[i]), joints);
        head->setProperty("role", QStringLiteral("heading"));
        head->setAlignment(Qt::AlignCenter);
        j->addWidget(head, 0, i + 1);
    }
    // Fields are created column by column so that Tab walks one joint at a time.
    for (int r = 0; r < static_cast<int>(fields.size()); ++r)
        j->addWidget(new QLabel(tr(fields[static_cast<std::size_t>(r)].label), joints), r + 1, 0);
    for (int i = 0; i < 3; ++i) {
        for (int r = 0; r < static_cast<int>(fields.size()); ++r) {
            const drivers::JointFieldSpec &q = fields[static_cast<std::size_t>(r)];
            const QString key = QStringLiteral("robot.joints.%1.%2").arg(QString::fromLatin1(kAxisNames[i]), drivers::jointFieldKey(i, q));
            const double range = i == 0 ? q.angularSpan : q.linearSpan;
            auto *f = addField(key, q.signedValue ? -range : 0.0, range, 3, drivers::jointFieldUnit(i, q));
            f->setParent(joints);
            j->addWidget(f, r + 1, i + 1);
        }
    }
    j->setColumnStretch(4, 1);
    contentLayout->addWidget(joints);
    contentLayout->addStretch();
    scroll->setWidget(content);
    layout->addWidget(scroll, 1);

    m_calibrationMessage = new QLabel(page);
    m_calibrationMessage->setObjectName(QStringLiteral("calibrationMessage"));
    m_calibrationMessage->setWordWrap(true);
    m_calibrationMessage->setProperty("error", false);
    m_calibrationMessage->setTextInteractionFlags(Qt::TextSelectableByMouse);
    layout->addWidget(m_calibrationMessage);

    auto *buttons = new QHBoxLayout;
    m_revisionLabel = new QLabel(page);
    buttons->addWidget(m_revisionLabel, 1);
    m_revertButton = new QPushButton(tr("Re&vert"), page);
    m_revertButton->setObjectName(QStringLiteral("revertButton"));
    m_saveButton = new QPushButton(tr("&Save"), page);
    m_saveButton->setObjectName(QStringLiteral("saveButton"));
    m_applyButton = new QPushButton(tr("Apply to P&LC"), page);
    m_applyButton->setObjectName(QStringLiteral("applyButton"));
    buttons->addWidget(m_revertButton);
    buttons->addWidget(m_saveButton);
    buttons->addWidget(m_applyButton);
    layout->addLayout(buttons);

    connect(m_revertButton, &QPushButton::clicked, this, [this] {
        loadFields(m_config);
        showCalibrationMessage(tr("Edits discarded: showing revision %1.").arg(m_config.revision), false);
    });
    connect(m_saveButton, &QPushButton::clicked, this, [this] { save(); });
    connect(m_applyButton, &QPushButton::clicked, this, [this] { applyToPlc(); });
    return page;
}

void TechnicianPanel::loadFields(const drivers::Config &c)
{
    m_loadingFields = true;
    auto set = [this](const QString &key, double value) {
        if (auto *f = qobject_cast<QDoubleSpinBox *>(m_fields.value(key)))
            f->setValue(value);
    };
    for (int i = 0; i < 3; ++i)
        set(QStringLiteral("robot.rcm_mm[%1]").arg(i), c.robot.rcm[i] / kMm);
    set(QStringLiteral("robot.tools.endoscope.offset_m_mm"), c.robot.endoscope.offsetM / kMm);
    set(QStringLiteral("robot.tools.instrument.offset_m_mm"), c.robot.instrument.offsetM / kMm);
    for (int i = 0; i < 3; ++i) {
        const core::JointLimits &l = c.robot.joints[static_cast<std::size_t>(i)];
        const QString p = QStringLiteral("robot.joints.%1.").arg(QString::fromLatin1(kAxisNames[i]));
        for (const drivers::JointFieldSpec &f : drivers::jointFields())
            set(p + drivers::jointFieldKey(i, f), l.*f.member / drivers::jointFieldScale(i));
    }
    m_watchdog->setValue(c.plc.watchdogMs);
    m_loadingFields = false;
    clearFieldErrors();
    m_revisionLabel->setText(tr("Revision %1 — %2").arg(m_config.revision).arg(m_configPath.isEmpty() ? tr("no file") : m_configPath));
}

drivers::Config TechnicianPanel::editedConfig() const
{
    drivers::Config c = m_config;
    auto get = [this](const QString &key) {
        auto *f = qobject_cast<QDoubleSpinBox *>(m_fields.value(key));
        return f ? f->value() : 0.0;
    };
    // Unchanged fields keep their exact value (the spin boxes round to their decimals).
    auto take = [&](double &si, const QString &key, double k) {
        auto *f = qobject_cast<QDoubleSpinBox *>(m_fields.value(key));
        if (!f)
            return;
        const double shown = QString::number(si / k, 'f', f->decimals()).toDouble();
        if (f->value() != shown)
            si = get(key) * k;
    };
    for (int i = 0; i < 3; ++i)
        take(c.robot.rcm[i], QStringLiteral("robot.rcm_mm[%1]").arg(i), kMm);
    take(c.robot.endoscope.offsetM, QStringLiteral("robot.tools.endoscope.offset_m_mm"), kMm);
    take(c.robot.instrument.offsetM, QStringLiteral("robot.tools.instrument.offset_m_mm"), kMm);
    for (int i = 0; i < 3; ++i) {
        core::JointLimits &l = c.robot.joints[static_cast<std::size_t>(i)];
        const QString p = QStringLiteral("robot.joints.%1.").arg(QString::fromLatin1(kAxisNames[i]));
        for (const drivers::JointFieldSpec &f : drivers::jointFields())
            take(l.*f.member, p + drivers::jointFieldKey(i, f), drivers::jointFieldScale(i));
    }
    c.plc.watchdogMs = m_watchdog->value();
    return c;
}

void TechnicianPanel::clearFieldErrors()
{
    for (QAbstractSpinBox *f : std::as_const(m_fields)) {
        if (f->property("invalid").toBool()) {
            f->setProperty("invalid", false);
            repolish(f);
        }
    }
}

void TechnicianPanel::showCalibrationMessage(const QString &text, bool error)
{
    m_calibrationMessage->setText(text);
    m_calibrationMessage->setProperty("error", error);
    repolish(m_calibrationMessage);
}

bool TechnicianPanel::validateEdits()
{
    clearFieldErrors();
    const auto error = drivers::ConfigStore::validate(editedConfig());
    if (!error) {
        showCalibrationMessage(QString(), false);
        return true;
    }
    if (QAbstractSpinBox *f = m_fields.value(error->key)) {
        f->setProperty("invalid", true);
        repolish(f);
    }
    showCalibrationMessage(tr("Refused: %1").arg(error->message()), true);
    return false;
}

void TechnicianPanel::setConfig(const drivers::Config &config, const QString &path)
{
    m_config = config;
    m_configPath = path;
    loadFields(config);
    showCalibrationMessage(QString(), false);
}

bool TechnicianPanel::save()
{
    if (!validateEdits())
        return false;
    if (m_configPath.isEmpty()) {
        showCalibrationMessage(tr("Not saved: no configuration file is set."), true);
        return false;
    }
    drivers::Config c = editedConfig();
    c.revision = m_config.revision + 1;
    if (const auto error = drivers::ConfigStore::save(m_configPath, c)) {
        if (QAbstractSpinBox *f = m_fields.value(error->key)) {
            f->setProperty("invalid", true);
            repolish(f);
        }
        showCalibrationMessage(tr("Not saved: %1").arg(error->message()), true);
        return false;
    }
    m_config = c;
    loadFields(m_config);
    showCalibrationMessage(tr("Saved revision %1 to %2 (previous version kept as %3.prev).")
                               .arg(c.revision)
                               .arg(m_configPath, QFileInfo(m_configPath).fileName()),
                           false);
    if (m_log)
        m_log->log(drivers::EventKind::Config, QStringLiteral("technician"),
                   QStringLiteral("configuration saved (revision %1)").arg(c.revision),
                   QJsonObject{{QStringLiteral("revision"), c.revision}, {QStringLiteral("path"), m_configPath}});
    emit configSaved(m_config);
    return true;
}

bool TechnicianPanel::applyToPlc()
{
    if (!validateEdits())
        return false;
    showCalibrationMessage(tr("Sending the joint limits and watchdog to the PLC…"), false);
    emit applyToPlcRequested(editedConfig());
    return true;
}

void TechnicianPanel::showApplyResult(bool ok, const QString &text)
{
    showCalibrationMessage(ok ? tr("PLC parameters written and read back: %1").arg(text)
                              : tr("PLC parameters NOT applied: %1").arg(text),
                           !ok);
}

// ---------------------------------------------------------------- Diagnostics

// ---------------------------------------------------------------- Plots

// ---------------------------------------------------------------- Event log

// ---------------------------------------------------------------- Snapshots

void TechnicianPanel::updateSnapshot(const drivers::ControlSnapshot &snapshot)
{
    m_snapshot = snapshot;
    m_haveSnapshot = true;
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
