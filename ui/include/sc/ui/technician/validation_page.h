#pragma once
/// \file validation_page.h
/// The technician's Validation screen: runs the seed paper's functional validation
/// (docs/validation.md) and shows its outcome. Self-contained like the other technician pages:
/// it asks through signals (runRequested, abortRequested) and shows what it is told (the run's
/// output lines, its end) and what the run wrote (summary.json, <run>.png in the output folder).

#include <QImage>
#include <QString>
#include <QStringList>
#include <QAbstractTableModel>
#include <QWidget>

#include <vector>

class QCheckBox;
class QComboBox;
class QLabel;
class QPlainTextEdit;
class QPushButton;
class QTabWidget;
class QTableView;

namespace sc::ui {

/// Draws one image scaled to the widget, aspect ratio kept, centred; a text when there is none.
class ValidationPlotView final : public QWidget {
    Q_OBJECT
public:
    explicit ValidationPlotView(QWidget *parent = nullptr);
    void setImage(const QImage &image, const QString &emptyText = {});
    const QImage &image() const { return m_image; }
    QSize sizeHint() const override { return {900, 600}; }

protected:
    void paintEvent(QPaintEvent *event) override;

private:
    QImage m_image;
    QString m_emptyText;
};

/// One row of the validation's results: a figure of a run, its value, tolerance and verdict.
struct ValidationResultRow {
    QString run, item, figure, value, tolerance;
    bool pass = false;
};

/// The results of a validation run as a table model (run, item, figure, value, tolerance, result).
class ValidationResultModel final : public QAbstractTableModel {
    Q_OBJECT
public:
    enum Column { RunColumn, ItemColumn, FigureColumn, ValueColumn, ToleranceColumn, ResultColumn, ColumnCount };
    using QAbstractTableModel::QAbstractTableModel;

    void setRows(std::vector<ValidationResultRow> rows);
    const ValidationResultRow &row(int r) const { return m_rows.at(static_cast<std::size_t>(r)); }
    /// The first row of \a run and \a item whose figure starts with \a figure; −1 if none.
    int find(const QString &run, const QString &item, const QString &figure) const;

    int rowCount(const QModelIndex &parent = {}) const override;
    int columnCount(const QModelIndex &parent = {}) const override;
    QVariant data(const QModelIndex &index, int role = Qt::DisplayRole) const override;
    QVariant headerData(int section, Qt::Orientation orientation, int role = Qt::DisplayRole) const override;

private:
    std::vector<ValidationResultRow> m_rows;
};

class ValidationPage final : public QWidget {
    Q_OBJECT
public:
    explicit ValidationPage(QWidget *parent = nullptr);
    ~ValidationPage() override;

    /// A run started: clears the log and the results, shows `directory`, disables Run.
    void showStarted(const QString &directory);
    /// One progress line of the run (`error`: from its stderr, shown in red).
    void appendLog(const QString &line, bool error = false);
    /// The run ended: exit code 0 pass, 1 fail, 2 error (with `message`); loads the results of
    /// `directory` when it holds a summary.json and enables Run again.
    void showFinished(int exitCode, const QString &message, const QString &directory);
    /// A run request was refused before it started (drives on, already running, ...).
    void showRefused(const QString &reason);

    /// Reads `directory`/summary.json into the result table and the run selector, and the runs'
    /// PNGs into the plot view. False with the reason (table cleared) when summary.json is
    /// missing or not a validation summary.
    bool loadResults(const QString &directory, QString *error = nullptr);

    /// The run names of the loaded summary, in order (e.g. sequential, simultaneous, scurve).
    QStringList runNames() const { return m_runNames; }
    /// Shows the plot of run `index` of runNames().
    void selectRun(int index);

    // Controls (objectNames in brackets) for the console wiring and the tests.
    QComboBox *modeSelector() const { return m_mode; }          ///< "validationMode": sequential, simultaneous, both
    QCheckBox *scurveCheck() const { return m_scurve; }         ///< "validationSCurve"
    QPushButton *runButton() const { return m_run; }            ///< "validationRun"
    QPushButton *abortButton() const { return m_abort; }        ///< "validationAbort"
    QLabel *statusLabel() const { return m_status; }            ///< "validationStatus"
    QLabel *directoryLabel() const { return m_directory; }      ///< "validationDirectory"
    QPlainTextEdit *logView() const { return m_log; }           ///< "validationLog"
    /// Columns: run, item (joint or step or tip), figure, value, tolerance, result.
    QTableView *resultTable() const { return m_table; }         ///< "validationResults"
    QTabWidget *views() const { return m_views; }               ///< "validationViews": results, plots, progress
    ValidationResultModel *results() const { return m_results; }
    QComboBox *plotSelector() const { return m_plotSelector; }  ///< "validationPlotRun"
    ValidationPlotView *plotView() const { return m_plot; }     ///< "validationPlot"
    bool isRunning() const { return m_running; }

signals:
    /// The technician pressed Run: `mode` sequential, simultaneous or both; `scurve` adds the
    /// S-curve run.
    void runRequested(const QString &mode, bool scurve);
    void abortRequested();

private:
    void setRunning(bool running);
    void clearResults();

    QComboBox *m_mode = nullptr;
    QCheckBox *m_scurve = nullptr;
    QPushButton *m_run = nullptr;
    QPushButton *m_abort = nullptr;
    QLabel *m_status = nullptr;
    QLabel *m_directory = nullptr;
    QPlainTextEdit *m_log = nullptr;
    QTableView *m_table = nullptr;
    QTabWidget *m_views = nullptr;
    ValidationResultModel *m_results = nullptr;
    QComboBox *m_plotSelector = nullptr;
    ValidationPlotView *m_plot = nullptr;
    QString m_resultDirectory;
    QStringList m_runNames;
    QStringList m_failingJoints; ///< of the loaded summary
    int m_failureCount = 0;
    std::vector<QImage> m_plots;
    bool m_running = false;
};

} // namespace sc::ui
