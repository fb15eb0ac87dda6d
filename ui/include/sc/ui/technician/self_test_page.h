#pragma once
/// \file self_test_page.h
/// The technician's "Self-test" page: the checklist of the pre-operative self-test, each line
/// turning green or red with its figure as the run goes, a Run button, "Allow motion" (asked
/// again before anything moves), Abort, and the result with the report's path. Widgets only:
/// it asks through signals and is told what happened (the app runs the test).

#include <QString>
#include <QWidget>

#include <functional>
#include <vector>

class QCheckBox;
class QLabel;
class QPushButton;
class QTableWidget;

namespace sc::ui {

/// One line of the checklist, as the page shows it.
struct ChecklistRow {
    QString id, group, title, limit, figure, detail;
    QString verdict; ///< "pending", "running", "passed", "failed", "skipped"
};

class SelfTestPage final : public QWidget {
    Q_OBJECT
public:
    explicit SelfTestPage(QWidget *parent = nullptr);

    /// The checks of the coming run (all pending).
    void setPlan(const std::vector<ChecklistRow> &rows);
    /// A check started or ended.
    void updateRow(const ChecklistRow &row);
    /// The run started: Run disabled, Abort enabled.
    void setRunning(bool running);
    /// The run ended: \a text says how, \a ok colours it.
    void showResult(bool ok, const QString &text);

    /// Asks the operator before motion (a modal question); tests replace it.
    void setMotionConfirmation(std::function<bool()> confirm) { m_confirm = std::move(confirm); }

    QTableWidget *table() const { return m_table; }       ///< "selfTestTable"
    QPushButton *runButton() const { return m_run; }       ///< "selfTestRunButton"
    QPushButton *abortButton() const { return m_abort; }   ///< "selfTestAbortButton"
    QCheckBox *allowMotion() const { return m_motion; }    ///< "selfTestAllowMotion"
    QLabel *resultLabel() const { return m_result; }       ///< "selfTestResult"
    /// The verdict shown for check \a id ("" when absent).
    QString verdictOf(const QString &id) const;
    /// The figure shown for check \a id: the measured value, or a prompt while it runs.
    QString figureOf(const QString &id) const;

signals:
    void runRequested(bool allowMotion);
    void abortRequested();

private:
    int rowOf(const QString &id) const;
    QTableWidget *m_table = nullptr;
    QPushButton *m_run = nullptr;
    QPushButton *m_abort = nullptr;
    QCheckBox *m_motion = nullptr;
    QLabel *m_result = nullptr;
    std::function<bool()> m_confirm;
};

} // namespace sc::ui
