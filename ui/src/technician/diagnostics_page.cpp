#include "sc/ui/technician/diagnostics_page.h"

#include "sc/drivers/plc_icd.h"

#include <QGroupBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QScrollBar>
#include <QTableWidget>
#include <QVBoxLayout>

#include <numbers>

namespace sc::ui {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0; ///< rad per degree

void setCell(QTableWidget *table, int row, int column, const QString &text)
{
    QTableWidgetItem *item = table->item(row, column);
    if (!item) {
        item = new QTableWidgetItem(text);
        item->setFlags(Qt::ItemIsEnabled | Qt::ItemIsSelectable);
        table->setItem(row, column, item);
    } else if (item->text() != text) {
        item->setText(text);
    }
}
} // namespace

/// Input register names of ICD-PLC v1 (int32 values: high word first).
QString DiagnosticsPage::registerName(int address)
{
    using namespace drivers::icd::ir;
    static const char *const single[] = {"STATUS", "FAULT_CODE", "HEARTBEAT_ECHO", "AXIS_HOMED", "LIMIT_SWITCH",
                                         "HOME_SENSOR", "AXIS_BUSY", "AXIS_FAULT"};
    if (address < PlcTimeMs)
        return QString::fromLatin1(single[address]);
    if (address < ActualPos)
        return QStringLiteral("PLC_TIME_MS (%1)").arg(address == PlcTimeMs ? QStringLiteral("high") : QStringLiteral("low"));
    if (address < PlcCycleUs) {
        static const char *const groups[] = {"ACTUAL_POS", "ACTUAL_VEL", "SETPOINT_POS", "SETPOINT_VEL", "SETPOINT_ACC"};
        const int offset = address - ActualPos;
        return QStringLiteral("%1_Q%2 (%3)")
            .arg(QString::fromLatin1(groups[offset / 6]))
            .arg(offset % 6 / 2 + 1)
            .arg(offset % 2 == 0 ? QStringLiteral("high") : QStringLiteral("low"));
    }
    switch (address) {
    case PlcCycleUs: return QStringLiteral("PLC_CYCLE_US");
    case IcdVersion: return QStringLiteral("ICD_VERSION");
    case CmdAck: return QStringLiteral("CMD_ACK");
    case CmdResult: return QStringLiteral("CMD_RESULT");
    default: return QStringLiteral("?");
    }
}

DiagnosticsPage::DiagnosticsPage(QWidget *parent) : QWidget(parent)
{
    QWidget *page = this;
    setObjectName(QStringLiteral("diagnosticsPage"));
    // The PLC's input registers (44 rows, scrolled) beside the Pico's telemetry and the loop. Every column is as wide as its text: a
    // technician reads each cell, none is cut (tst_layout checks).
    auto *top = new QHBoxLayout(page);

    m_registerTable = new QTableWidget(drivers::icd::kInputCount, 4, page);
    m_registerTable->setObjectName(QStringLiteral("registerTable"));
    m_registerTable->setHorizontalHeaderLabels({tr("Addr"), tr("Name (ICD)"), tr("Hex"), tr("Dec")});
    m_registerTable->verticalHeader()->hide();
    m_registerTable->setAlternatingRowColors(true);
    m_registerTable->setEditTriggers(QAbstractItemView::NoEditTriggers);
    m_registerTable->setTextElideMode(Qt::ElideNone);
    m_registerTable->verticalHeader()->setDefaultSectionSize(26);
    for (int a = 0; a < drivers::icd::kInputCount; ++a) {
        setCell(m_registerTable, a, 0, QString::number(a));
        setCell(m_registerTable, a, 1, registerName(a));
        setCell(m_registerTable, a, 2, QStringLiteral("0xDDDD")); // the widest values, for the columns' widths
        setCell(m_registerTable, a, 3, QStringLiteral("88888"));
    }
    m_registerTable->resizeColumnsToContents();
    m_registerTable->horizontalHeader()->setStretchLastSection(true);
    int width = m_registerTable->verticalScrollBar()->sizeHint().width() + 2 * m_registerTable->frameWidth();
    for (int c = 0; c < 4; ++c)
        width += m_registerTable->columnWidth(c);
    m_registerTable->setMinimumWidth(width);
    for (int a = 0; a < drivers::icd::kInputCount; ++a) {
        setCell(m_registerTable, a, 2, QStringLiteral("0x0000"));
        setCell(m_registerTable, a, 3, QStringLiteral("0"));
    }
    top->addWidget(m_registerTable, 3);

    auto *right = new QVBoxLayout;
    auto *pico = new QGroupBox(tr("Pico telemetry"), page);
    auto *picoLayout = new QVBoxLayout(pico);
    m_telemetry = new QLabel(pico);
    m_telemetry->setObjectName(QStringLiteral("picoTelemetry"));
    m_telemetry->setProperty("role", QStringLiteral("value"));
    m_telemetry->setWordWrap(true);
    picoLayout->addWidget(m_telemetry);
    right->addWidget(pico);

    auto *loop = new QGroupBox(tr("Control loop"), page);
    auto *loopLayout = new QVBoxLayout(loop);
    m_loopLabel = new QLabel(loop);
    m_loopLabel->setObjectName(QStringLiteral("loopPeriod"));
    m_loopLabel->setProperty("role", QStringLiteral("value"));
    m_loopLabel->setWordWrap(true);
    loopLayout->addWidget(m_loopLabel);
    right->addWidget(loop);
    right->addStretch();
    for (QLabel *l : {m_telemetry, m_loopLabel})
        l->setStyleSheet(QStringLiteral("font-size: 11pt;"));
    top->addLayout(right, 2);

    // The links' health, round trip and age are not repeated here: the status panel beside the
    // page shows them, always in view (at 1280×720 a second table of them was cut).
}

void DiagnosticsPage::refresh(const drivers::ControlSnapshot &s)
{
    for (int a = 0; a < drivers::icd::kInputCount; ++a) {
        const std::uint16_t v = s.plcRegisters[static_cast<std::size_t>(a)];
        setCell(m_registerTable, a, 2, QStringLiteral("0x%1").arg(v, 4, 16, QLatin1Char('0')).toUpper().replace(QLatin1String("0X"), QLatin1String("0x")));
        setCell(m_registerTable, a, 3, QString::number(v));
    }
    m_telemetry->setText(tr("flags 0x%1, axis faults 0x%2\n"
                            "measured r %3° p %4° y %5° grip %6\n"
                            "target   r %7° p %8° y %9° grip %10\n"
                            "currents %11 / %12 / %13 / %14 mA")
                             .arg(s.picoFlags, 2, 16, QLatin1Char('0'))
                             .arg(s.picoAxisFaults, 2, 16, QLatin1Char('0'))
                             .arg(s.wristMeasured.roll / kDeg, 0, 'f', 1)
                             .arg(s.wristMeasured.pitch / kDeg, 0, 'f', 1)
                             .arg(s.wristMeasured.yaw / kDeg, 0, 'f', 1)
                             .arg(s.wristMeasured.grip, 0, 'f', 2)
                             .arg(s.wristTarget.roll / kDeg, 0, 'f', 1)
                             .arg(s.wristTarget.pitch / kDeg, 0, 'f', 1)
                             .arg(s.wristTarget.yaw / kDeg, 0, 'f', 1)
                             .arg(s.wristTarget.grip, 0, 'f', 2)
                             .arg(s.wristCurrentMa[0])
                             .arg(s.wristCurrentMa[1])
                             .arg(s.wristCurrentMa[2])
                             .arg(s.wristCurrentMa[3]));
    m_loopLabel->setText(tr("period p50 %1 µs, p99 %2 µs\njitter p99 %3 µs, %4 cycles\nPLC time %5 ms")
                             .arg(s.periodP50Us, 0, 'f', 0)
                             .arg(s.periodP99Us, 0, 'f', 0)
                             .arg(s.jitterP99Us, 0, 'f', 0)
                             .arg(s.cycles)
                             .arg(s.plcTimeMs));
}

} // namespace sc::ui
