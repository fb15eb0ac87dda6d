#include "sc/ui/technician/self_test_page.h"

#include <QCheckBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QMessageBox>
#include <QPushButton>
#include <QTableWidget>
#include <QVBoxLayout>

namespace sc::ui {

namespace {

enum Column { CheckColumn, LimitColumn, FigureColumn, VerdictColumn, ColumnCount };

QColor verdictColour(const QString &verdict)
{
    if (verdict == QLatin1String("passed"))
        return QColor(0x2e, 0x7d, 0x32);
    if (verdict == QLatin1String("failed"))
        return QColor(0xc6, 0x28, 0x28);
    if (verdict == QLatin1String("running"))
        return QColor(0xf9, 0xa8, 0x25);
    return QColor(0x37, 0x47, 0x4f);
}

} // namespace

SelfTestPage::SelfTestPage(QWidget *parent) : QWidget(parent)
{
    setObjectName(QStringLiteral("selfTestPage"));
    auto *layout = new QVBoxLayout(this);
    auto *intro = new QLabel(tr("Proves the links, the devices and the safety chain of this robot before a case. "
                                "Nothing moves unless motion is allowed, and you are asked again before it does. "
                                "The E-stop works throughout."), this);
    intro->setWordWrap(true);
    layout->addWidget(intro);
    auto *row = new QHBoxLayout;
    m_run = new QPushButton(tr("&Run self-test"), this);
    m_run->setObjectName(QStringLiteral("selfTestRunButton"));
    m_motion = new QCheckBox(tr("Allow &motion (homing, small moves)"), this);
    m_motion->setToolTip(tr("Home, probe the PLC's soft limits, then move each axis 1° / 2 mm and back"));
    m_motion->setMinimumWidth(m_motion->sizeHint().width());
    m_motion->setObjectName(QStringLiteral("selfTestAllowMotion"));
    m_abort = new QPushButton(tr("&Abort"), this);
    m_abort->setObjectName(QStringLiteral("selfTestAbortButton"));
    m_abort->setEnabled(false);
    row->addWidget(m_run);
    row->addWidget(m_motion, 1);
    row->addWidget(m_abort);
    layout->addLayout(row);
    m_table = new QTableWidget(0, ColumnCount, this);
    m_table->setObjectName(QStringLiteral("selfTestTable"));
    m_table->setHorizontalHeaderLabels({tr("Check"), tr("Limit"), tr("Measured"), tr("Verdict")});
    m_table->verticalHeader()->setVisible(false);
    m_table->setEditTriggers(QAbstractItemView::NoEditTriggers);
    m_table->setSelectionMode(QAbstractItemView::NoSelection);
    m_table->setWordWrap(true);
    m_table->horizontalHeader()->setSectionResizeMode(CheckColumn, QHeaderView::Stretch);
    m_table->horizontalHeader()->setSectionResizeMode(LimitColumn, QHeaderView::Stretch);
    m_table->horizontalHeader()->setSectionResizeMode(FigureColumn, QHeaderView::Stretch);
    m_table->horizontalHeader()->setSectionResizeMode(VerdictColumn, QHeaderView::ResizeToContents);
    // Rows follow their wrapped text whenever the columns change width (a row sized once, when
    // the columns were narrow, stayed four times too high).
    m_table->verticalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
    layout->addWidget(m_table, 1);
    m_result = new QLabel(this);
    m_result->setObjectName(QStringLiteral("selfTestResult"));
    m_result->setWordWrap(true);
    m_result->setTextInteractionFlags(Qt::TextSelectableByMouse);
    layout->addWidget(m_result);

    m_confirm = [this] {
        return QMessageBox::question(this, tr("Allow motion?"),
                                     tr("The robot will home (if needed) and move each axis by 1° or 2 mm and back.\n"
                                        "Clear the workspace: no patient, no person within reach of the arm.\n\nStart the motion checks?"),
                                     QMessageBox::Yes | QMessageBox::No, QMessageBox::No)
               == QMessageBox::Yes;
    };
    connect(m_run, &QPushButton::clicked, this, [this] {
        const bool motion = m_motion->isChecked();
        if (motion && !m_confirm())
            return;
        emit runRequested(motion);
    });
    connect(m_abort, &QPushButton::clicked, this, &SelfTestPage::abortRequested);
}

int SelfTestPage::rowOf(const QString &id) const
{
    for (int r = 0; r < m_table->rowCount(); ++r)
        if (m_table->item(r, CheckColumn)->data(Qt::UserRole).toString() == id)
            return r;
    return -1;
}

QString SelfTestPage::verdictOf(const QString &id) const
{
    const int r = rowOf(id);
    return r < 0 ? QString() : m_table->item(r, VerdictColumn)->data(Qt::UserRole).toString();
}

QString SelfTestPage::figureOf(const QString &id) const
{
    const int r = rowOf(id);
    return r < 0 ? QString() : m_table->item(r, FigureColumn)->text();
}

void SelfTestPage::setPlan(const std::vector<ChecklistRow> &rows)
{
    m_table->setRowCount(0);
    for (const ChecklistRow &row : rows) {
        const int r = m_table->rowCount();
        m_table->insertRow(r);
        auto *check = new QTableWidgetItem(QStringLiteral("%1\n%2").arg(row.id, row.title));
        check->setData(Qt::UserRole, row.id);
        m_table->setItem(r, CheckColumn, check);
        m_table->setItem(r, LimitColumn, new QTableWidgetItem(row.limit));
        m_table->setItem(r, FigureColumn, new QTableWidgetItem(row.detail));
        auto *verdict = new QTableWidgetItem(tr("pending"));
        verdict->setData(Qt::UserRole, QStringLiteral("pending"));
        m_table->setItem(r, VerdictColumn, verdict);
        updateRow(row);
    }
    m_result->clear();
}

void SelfTestPage::updateRow(const ChecklistRow &row)
{
    const int r = rowOf(row.id);
    if (r < 0)
        return;
    const QString verdict = row.verdict.isEmpty() ? QStringLiteral("pending") : row.verdict;
    QString figure = row.figure;
    if (!row.detail.isEmpty() && verdict != QLatin1String("passed"))
        figure = figure.isEmpty() ? row.detail : figure + QStringLiteral("\n") + row.detail;
    m_table->item(r, FigureColumn)->setText(figure);
    QTableWidgetItem *v = m_table->item(r, VerdictColumn);
    v->setText(verdict.toUpper());
    v->setData(Qt::UserRole, verdict);
    const QColor c = verdictColour(verdict);
    for (int col = 0; col < ColumnCount; ++col) {
        m_table->item(r, col)->setBackground(c.darker(verdict == QLatin1String("pending") ? 200 : 160));
        m_table->item(r, col)->setForeground(Qt::white);
    }
    m_table->resizeRowToContents(r);
    if (verdict == QLatin1String("running"))
        m_table->scrollToItem(v);
}

void SelfTestPage::setRunning(bool running)
{
    m_run->setEnabled(!running);
    m_motion->setEnabled(!running);
    m_abort->setEnabled(running);
    if (running)
        m_result->setText(tr("Running… (the E-stop works throughout)"));
}

void SelfTestPage::showResult(bool ok, const QString &text)
{
    m_result->setText(text);
    m_result->setStyleSheet(ok ? QStringLiteral("color: #a5d6a7; font-weight: bold;") : QStringLiteral("color: #ff8a80; font-weight: bold;"));
}

} // namespace sc::ui
