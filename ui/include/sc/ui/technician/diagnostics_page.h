#pragma once
/// \file diagnostics_page.h
/// The technician's "Diagnostics" page: the PLC's input registers (ICD-PLC v1, hex and decimal),
/// the Pico's telemetry and the control loop's timing (the links are on the status panel beside it),
/// redrawn from the latest snapshot while the page is visible.

#include "sc/drivers/control_loop.h"

#include <QWidget>

class QLabel;
class QTableWidget;

namespace sc::ui {

class DiagnosticsPage final : public QWidget {
    Q_OBJECT
public:
    explicit DiagnosticsPage(QWidget *parent = nullptr);

    /// Shows \a snapshot (cells are rewritten only when their text changes).
    void refresh(const drivers::ControlSnapshot &snapshot);

    QTableWidget *registerTable() const { return m_registerTable; } ///< "registerTable", 44 rows
    QLabel *telemetryLabel() const { return m_telemetry; }          ///< "picoTelemetry"
    QLabel *loopLabel() const { return m_loopLabel; }               ///< "loopPeriod"

    /// The ICD-PLC v1 name of input register \a address ("ACTUAL_POS_Q2 (low)").
    static QString registerName(int address);

private:
    QTableWidget *m_registerTable = nullptr;
    QLabel *m_telemetry = nullptr;
    QLabel *m_loopLabel = nullptr;
};

} // namespace sc::ui
