#include "sc/ui/technician/homing_page.h"

#include "repolish.h"

#include "sc/drivers/pico_codec.h"

#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QPushButton>
#include <QStringList>
#include <QStyle>
#include <QVBoxLayout>

namespace sc::ui {
namespace {

const char *const kAxisNames[3] = {"q1", "q2", "q3"};

QLabel *makeLamp(const QString &text, QWidget *parent)
{
    auto *lamp = new QLabel(text, parent);
    lamp->setProperty("lamp", true);
    lamp->setProperty("lampState", QStringLiteral("off"));
    return lamp;
}

/// Changes a lamp only when its colour changes (cheap at the refresh rate).
void setLamp(QLabel *lamp, bool on, const char *onColour)
{
    const QString want = on ? QString::fromLatin1(onColour) : QStringLiteral("off");
    if (lamp->property("lampState").toString() == want)
        return;
    lamp->setProperty("lampState", want);
    lamp->setAccessibleDescription(on ? QStringLiteral("on") : QStringLiteral("off"));
    repolish(lamp);
}

QString maskText(quint16 mask)
{
    QStringList axes;
    for (int i = 0; i < 3; ++i)
        if (mask & (1u << i))
            axes << QString::fromLatin1(kAxisNames[i]);
    return axes.isEmpty() ? QStringLiteral("none") : axes.join(QStringLiteral(", "));
}

} // namespace

HomingPage::HomingPage(QWidget *parent) : QWidget(parent)
{
    QWidget *page = this;
    setObjectName(QStringLiteral("homingPage"));
    auto *layout = new QVBoxLayout(page);

    auto *buttons = new QHBoxLayout;
    for (int i = 0; i < 3; ++i) {
        auto *b = new QPushButton(tr("Home q&%1").arg(i + 1), page);
        b->setObjectName(QStringLiteral("homeQ%1Button").arg(i + 1));
        buttons->addWidget(b);
        m_homeButtons[static_cast<std::size_t>(i)] = b;
        const auto mask = static_cast<quint8>(1u << i);
        connect(b, &QPushButton::clicked, this, [this, mask] { requestHome(mask); });
    }
    m_homeAllButton = new QPushButton(tr("Home &all"), page);
    m_homeAllButton->setObjectName(QStringLiteral("homeAllButton"));
    buttons->addWidget(m_homeAllButton);
    // All: the three axes and, with the instrument, its wrist (bit 3; ignored for the endoscope).
    connect(m_homeAllButton, &QPushButton::clicked, this, [this] { requestHome(0xF); });
    buttons->addStretch();
    layout->addLayout(buttons);

    m_stateLabel = new QLabel(page);
    m_stateLabel->setObjectName(QStringLiteral("homingState"));
    layout->addWidget(m_stateLabel);

    auto *box = new QGroupBox(tr("Sensors"), page);
    auto *grid = new QGridLayout(box);
    grid->setHorizontalSpacing(12);
    const QStringList rows{tr("Limit −"), tr("Limit +"), tr("Home sensor"), tr("Homed"), tr("Busy")};
    for (int r = 0; r < rows.size(); ++r)
        grid->addWidget(new QLabel(rows[r], box), r + 1, 0);
    for (int i = 0; i < 3; ++i) {
        auto *head = new QLabel(QString::fromLatin1(kAxisNames[i]), box);
        head->setProperty("role", QStringLiteral("heading"));
        head->setAlignment(Qt::AlignCenter);
        grid->addWidget(head, 0, i + 1);
        const auto k = static_cast<std::size_t>(i);
        m_limitLamps[2 * k] = makeLamp(QStringLiteral("%1−").arg(QString::fromLatin1(kAxisNames[i])), box);
        m_limitLamps[2 * k + 1] = makeLamp(QStringLiteral("%1+").arg(QString::fromLatin1(kAxisNames[i])), box);
        m_homeSensorLamps[k] = makeLamp(tr("HOME"), box);
        m_homedLamps[k] = makeLamp(tr("HOMED"), box);
        m_busyLamps[k] = makeLamp(tr("BUSY"), box);
        m_limitLamps[2 * k]->setObjectName(QStringLiteral("limitLamp%1").arg(2 * i));
        m_limitLamps[2 * k + 1]->setObjectName(QStringLiteral("limitLamp%1").arg(2 * i + 1));
        m_homeSensorLamps[k]->setObjectName(QStringLiteral("homeSensorLamp%1").arg(i));
        m_homedLamps[k]->setObjectName(QStringLiteral("homedLamp%1").arg(i));
        m_busyLamps[k]->setObjectName(QStringLiteral("busyLamp%1").arg(i));
        grid->addWidget(m_limitLamps[2 * k], 1, i + 1);
        grid->addWidget(m_limitLamps[2 * k + 1], 2, i + 1);
        grid->addWidget(m_homeSensorLamps[k], 3, i + 1);
        grid->addWidget(m_homedLamps[k], 4, i + 1);
        grid->addWidget(m_busyLamps[k], 5, i + 1);
    }
    grid->setColumnStretch(4, 1);
    layout->addWidget(box);

    m_progress = new QLabel(page);
    m_progress->setObjectName(QStringLiteral("homingProgress"));
    m_progress->setWordWrap(true);
    layout->addWidget(m_progress);
    m_result = new QLabel(tr("No homing run yet."), page);
    m_result->setObjectName(QStringLiteral("homingResult"));
    m_result->setWordWrap(true);
    layout->addWidget(m_result);
    layout->addStretch();
}

void HomingPage::requestHome(quint8 mask)
{
    m_maskRequested = mask;
    m_result->setText(tr("Homing %1 requested…").arg(maskText(mask)));
    emit homeRequested(mask);
}

void HomingPage::track(const drivers::ControlSnapshot &s)
{
    using core::SystemState;
    if (s.state == SystemState::Homing && m_prevState != SystemState::Homing) {
        m_active = true;
        m_result->setText(tr("Homing %1…").arg(maskText(m_maskRequested)));
    } else if (m_active && s.state != SystemState::Homing) {
        m_active = false;
        if (s.state == SystemState::Fault || s.state == SystemState::EStop || s.state == SystemState::Disconnected) {
            m_result->setText(tr("Homing FAILED: %1").arg(s.faultText.isEmpty() ? QString::fromLatin1(core::describe(s.state)) : s.faultText));
        } else if ((s.homedMask & m_maskRequested & 0x7) == (m_maskRequested & 0x7)
                   && (!(m_maskRequested & 0x8) || s.tool == core::ToolKind::Endoscope
                       || (s.picoFlags & drivers::pico::kFlagHomed))) {
            m_result->setText(tr("Homed: %1 (all homed: %2)").arg(maskText(m_maskRequested), maskText(s.homedMask)));
        } else {
            const quint8 missing = m_maskRequested & 0x7 & ~s.homedMask;
            const QString what = missing ? maskText(missing) : tr("the instrument's wrist");
            m_result->setText(tr("Homing ended without homing %1 (homed: %2)").arg(what, maskText(s.homedMask)));
        }
    }
    m_prevState = s.state;
}

void HomingPage::refresh(const drivers::ControlSnapshot &s)
{
    const bool canHome = s.state == core::SystemState::Enabled || s.state == core::SystemState::Ready;
    for (QPushButton *b : m_homeButtons)
        b->setEnabled(canHome);
    m_homeAllButton->setEnabled(canHome);
    m_stateLabel->setText(tr("State: %1%2").arg(QString::fromLatin1(core::describe(s.state)),
                                                canHome || s.state == core::SystemState::Homing ? QString() : tr(" — homing needs the drives enabled (Enabled or Ready)")));
    for (int b = 0; b < 6; ++b)
        setLamp(m_limitLamps[static_cast<std::size_t>(b)], s.limitSwitches & (1u << b), "red");
    for (std::size_t i = 0; i < 3; ++i) {
        setLamp(m_homeSensorLamps[i], s.homeSensors & (1u << i), "amber");
        setLamp(m_homedLamps[i], s.homedMask & (1u << i), "green");
        setLamp(m_busyLamps[i], s.busyMask & (1u << i), "amber");
    }
    if (s.state == core::SystemState::Homing)
        m_progress->setText(tr("Homing in progress — moving: %1; at home sensor: %2; homed so far: %3")
                                      .arg(maskText(s.busyMask), maskText(s.homeSensors), maskText(s.homedMask)));
    else
        m_progress->setText(tr("Homed axes: %1").arg(maskText(s.homedMask)));
}

} // namespace sc::ui
