#include "sc/ui/main_window.h"

#include <QGridLayout>
#include <QHBoxLayout>
#include <QLabel>
#include <QPushButton>
#include <QShortcut>
#include <QStackedWidget>
#include <QStatusBar>
#include <QVBoxLayout>

namespace sc::ui {

QString consoleStyleSheet()
{
    return QStringLiteral(R"(
QWidget { background: #10161c; color: #eef3f7; font-family: "DejaVu Sans"; font-size: 13pt; }
QLabel { background: transparent; }
QFrame#statusPanel, QFrame#controlsPanel { background: #18222b; border: 1px solid #2c3a46; border-radius: 6px; }
QLabel[role="heading"] { font-size: 13pt; font-weight: bold; color: #9fb3c4; }
QLabel[role="value"] { font-family: "DejaVu Sans Mono"; }
QLabel[role="name"] { color: #9fb3c4; }
QWidget#statusView QLabel { font-size: 11pt; }
QWidget#statusView QLabel[role="heading"] { font-size: 11pt; padding-top: 4px; }
QPushButton { background: #26435a; border: 2px solid #3c6683; border-radius: 6px; padding: 6px 10px; min-height: 36px; font-size: 12pt; }
QPushButton:focus { border-color: #ffd54f; }
QPushButton:disabled { color: #6c7a86; background: #1c2630; border-color: #2c3a46; }
QPushButton#estopButton { background: #c62828; border: 3px solid #ff8a80; color: white; font-size: 22pt;
                          font-weight: bold; min-height: 72px; min-width: 180px; }
QPushButton#estopButton:pressed { background: #8e0000; }
QStatusBar { background: #0b1014; color: #cfd8dc; }
QCheckBox::indicator { width: 20px; height: 20px; border: 2px solid #5f8fb0; border-radius: 3px; background: #10161c; }
QCheckBox::indicator:checked { background: #4fc3f7; border-color: #b3e5fc; }
QCheckBox:focus { color: #ffd54f; }
)");
}

MainWindow::MainWindow(QWidget *parent) : QMainWindow(parent)
{
    setWindowTitle(tr("Surgeon Console"));
    setObjectName(QStringLiteral("mainWindow"));
    setMinimumSize(1024, 600);

    auto *central = new QWidget(this);
    auto *grid = new QGridLayout(central);
    grid->setContentsMargins(8, 8, 8, 8);
    grid->setSpacing(8);

    m_centre = new QStackedWidget(central);
    m_cameraArea = new QFrame(m_centre);
    m_cameraArea->setObjectName(QStringLiteral("cameraArea"));
    m_centre->addWidget(m_cameraArea);
    auto *camLayout = new QVBoxLayout(m_cameraArea);
    camLayout->setContentsMargins(0, 0, 0, 0);
    auto *noCamera = new QLabel(tr("No camera"), m_cameraArea);
    noCamera->setAlignment(Qt::AlignCenter);
    camLayout->addWidget(noCamera);

    auto *status = new QFrame(central);
    status->setObjectName(QStringLiteral("statusPanel"));
    status->setMinimumWidth(430);
    // The status view's state banner is its heading.
    auto *statusLayout = new QVBoxLayout(status);
    statusLayout->setContentsMargins(0, 0, 0, 0);
    statusLayout->addStretch(1);
    m_statusPanel = status;

    auto *controls = new QFrame(central);
    controls->setObjectName(QStringLiteral("controlsPanel"));
    auto *controlsLayout = new QHBoxLayout(controls);
    controlsLayout->addStretch(1);
    m_estopButton = new QPushButton(tr("E-STOP"), controls);
    m_estopButton->setObjectName(QStringLiteral("estopButton"));
    controlsLayout->addWidget(m_estopButton);
    m_controlsPanel = controls;

    grid->addWidget(m_centre, 0, 0);
    grid->addWidget(m_statusPanel, 0, 1);
    grid->addWidget(m_controlsPanel, 1, 0, 1, 2);
    grid->setColumnStretch(0, 1);
    grid->setRowStretch(0, 1);
    setCentralWidget(central);

    // On the press: an emergency stop does not wait for the button to be released.
    connect(m_estopButton, &QPushButton::pressed, this, &MainWindow::estopRequested);
    // E-stop on the keyboard too: F12 and Pause, application-wide.
    for (const QKeySequence &key : {QKeySequence(Qt::Key_F12), QKeySequence(Qt::Key_Pause)}) {
        auto *sc = new QShortcut(key, this);
        sc->setContext(Qt::ApplicationShortcut);
        connect(sc, &QShortcut::activated, this, &MainWindow::estopRequested);
    }
    m_estopButton->setToolTip(tr("Emergency stop — also F12 or Pause"));
    statusBar()->showMessage(tr("Starting…"));
}

void MainWindow::setCameraWidget(QWidget *widget)
{
    auto *layout = m_cameraArea->layout();
    while (QLayoutItem *item = layout->takeAt(0)) {
        delete item->widget();
        delete item;
    }
    widget->setParent(m_cameraArea);
    layout->addWidget(widget);
}

void MainWindow::setStatusWidget(QWidget *widget)
{
    auto *layout = static_cast<QVBoxLayout *>(m_statusPanel->layout());
    widget->setParent(m_statusPanel);
    layout->insertWidget(0, widget, 1);
}

void MainWindow::setControlsWidget(QWidget *widget)
{
    auto *layout = static_cast<QHBoxLayout *>(m_controlsPanel->layout());
    widget->setParent(m_controlsPanel);
    layout->insertWidget(0, widget, 1);
}

void MainWindow::setTechnicianWidget(QWidget *widget)
{
    if (m_centre->count() > 1) {
        QWidget *old = m_centre->widget(1);
        m_centre->removeWidget(old);
        delete old;
    }
    m_centre->addWidget(widget);
}

void MainWindow::showTechnician(bool show)
{
    if (m_centre->count() > 1)
        m_centre->setCurrentIndex(show ? 1 : 0);
}

bool MainWindow::technicianShown() const
{
    return m_centre->currentIndex() == 1;
}

void MainWindow::showMessage(const QString &text)
{
    statusBar()->showMessage(text);
}

} // namespace sc::ui
