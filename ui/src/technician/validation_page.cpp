#include "sc/ui/technician/validation_page.h"

#include <QCheckBox>
#include <QComboBox>
#include <QDir>
#include <QFile>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QLabel>
#include <QPainter>
#include <QPlainTextEdit>
#include <QPushButton>
#include <QTabWidget>
#include <QTableView>
#include <QVBoxLayout>

namespace sc::ui {

namespace {

const QColor kPass(0x2e, 0x7d, 0x32);
const QColor kFail(0xc6, 0x28, 0x28);

QString number(double v)
{
    return QString::number(v, 'g', 4);
}

/// The unit of a figure of a joint whose position unit is `unit` (deg or mm).
QString figureUnit(const QString &unit, int quantity)
{
    return unit + (quantity == 1 ? QStringLiteral("/s") : quantity == 2 ? QStringLiteral("/s²") : QString());
}

} // namespace

void ValidationResultModel::setRows(std::vector<ValidationResultRow> rows)
{
    beginResetModel();
    m_rows = std::move(rows);
    endResetModel();
}

int ValidationResultModel::find(const QString &run, const QString &item, const QString &figure) const
{
    for (std::size_t r = 0; r < m_rows.size(); ++r)
        if (m_rows[r].run == run && m_rows[r].item == item && m_rows[r].figure.startsWith(figure))
            return static_cast<int>(r);
    return -1;
}

int ValidationResultModel::rowCount(const QModelIndex &parent) const
{
    return parent.isValid() ? 0 : static_cast<int>(m_rows.size());
}

int ValidationResultModel::columnCount(const QModelIndex &parent) const
{
    return parent.isValid() ? 0 : ColumnCount;
}

QVariant ValidationResultModel::data(const QModelIndex &index, int role) const
{
    if (!index.isValid() || index.row() >= rowCount())
        return {};
    const ValidationResultRow &r = row(index.row());
    switch (role) {
    case Qt::DisplayRole:
        switch (index.column()) {
        case RunColumn: return r.run;
        case ItemColumn: return r.item;
        case FigureColumn: return r.figure;
        case ValueColumn: return r.value;
        case ToleranceColumn: return r.tolerance;
        case ResultColumn: return r.pass ? tr("PASS") : tr("FAIL");
        }
        return {};
    case Qt::ForegroundRole:
        return index.column() == ResultColumn ? QVariant(r.pass ? kPass : kFail) : QVariant();
    case Qt::FontRole:
        if (index.column() == ResultColumn) {
            QFont f;
            f.setBold(true);
            return f;
        }
        return {};
    case Qt::TextAlignmentRole:
        return index.column() == ValueColumn || index.column() == ToleranceColumn ? QVariant(Qt::AlignRight | Qt::AlignVCenter) : QVariant();
    }
    return {};
}

QVariant ValidationResultModel::headerData(int section, Qt::Orientation orientation, int role) const
{
    if (orientation != Qt::Horizontal || role != Qt::DisplayRole)
        return {};
    static const char *const names[] = {"Run", "Item", "Figure", "Value", "Tolerance", "Result"};
    return section >= 0 && section < ColumnCount ? tr(names[section]) : QVariant();
}

ValidationPlotView::ValidationPlotView(QWidget *parent) : QWidget(parent)
{
    setObjectName(QStringLiteral("validationPlot"));
    setMinimumSize(300, 200);
    setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Expanding);
}

void ValidationPlotView::setImage(const QImage &image, const QString &emptyText)
{
    m_image = image;
    m_emptyText = emptyText;
    update();
}

void ValidationPlotView::paintEvent(QPaintEvent *)
{
    QPainter p(this);
    p.fillRect(rect(), QColor(0x1e, 0x1e, 0x1e));
    if (m_image.isNull()) {
        p.setPen(QColor(0xb0, 0xb0, 0xb0));
        p.drawText(rect(), Qt::AlignCenter | Qt::TextWordWrap, m_emptyText);
        return;
    }
    const QSize scaled = m_image.size().scaled(size(), Qt::KeepAspectRatio);
    const QRect target(QPoint((width() - scaled.width()) / 2, (height() - scaled.height()) / 2), scaled);
    p.setRenderHint(QPainter::SmoothPixmapTransform);
    p.drawImage(target, m_image);
}

ValidationPage::ValidationPage(QWidget *parent) : QWidget(parent)
{
    setObjectName(QStringLiteral("validationPage"));
    auto *root = new QVBoxLayout(this);

    auto *controls = new QHBoxLayout;
    controls->addWidget(new QLabel(tr("Runs:"), this));
    m_mode = new QComboBox(this);
    m_mode->setObjectName(QStringLiteral("validationMode"));
    m_mode->addItem(tr("Sequential (q1, q2, q3)"), QStringLiteral("sequential"));
    m_mode->addItem(tr("Simultaneous (q1+q2, q3)"), QStringLiteral("simultaneous"));
    m_mode->addItem(tr("Both"), QStringLiteral("both"));
    m_mode->setCurrentIndex(2);
    controls->addWidget(m_mode);
    m_scurve = new QCheckBox(tr("S-curve run"), this);
    m_scurve->setMinimumWidth(m_scurve->sizeHint().width());
    m_scurve->setObjectName(QStringLiteral("validationSCurve"));
    m_scurve->setToolTip(tr("Also run the simultaneous plan with the jerk-limited S-curve (PROFILE 1)"));
    controls->addWidget(m_scurve);
    m_run = new QPushButton(tr("&Run validation"), this);
    m_run->setObjectName(QStringLiteral("validationRun"));
    m_run->setToolTip(tr("Drives must be off. The robot homes, goes to A and moves to B: keep the workspace clear."));
    controls->addWidget(m_run);
    m_abort = new QPushButton(tr("&Abort"), this);
    m_abort->setObjectName(QStringLiteral("validationAbort"));
    m_abort->setEnabled(false);
    controls->addWidget(m_abort);
    controls->addStretch(1);
    root->addLayout(controls);

    m_status = new QLabel(tr("Not run yet. Runs the paper's A → B validation on the robot and compares planned with measured motion."), this);
    m_status->setObjectName(QStringLiteral("validationStatus"));
    m_status->setWordWrap(true);
    root->addWidget(m_status);
    m_directory = new QLabel(this);
    m_directory->setObjectName(QStringLiteral("validationDirectory"));
    m_directory->setTextInteractionFlags(Qt::TextSelectableByMouse);
    m_directory->setWordWrap(true); // the path on a line of its own when it is long
    root->addWidget(m_directory);

    // Results, plots and progress each take the page's whole width: side by side, the table
    // scrolled sideways and the plot was too small to read at 1280×720.
    m_views = new QTabWidget(this);
    m_views->setObjectName(QStringLiteral("validationViews"));
    m_results = new ValidationResultModel(this);
    m_table = new QTableView(m_views);
    m_table->setObjectName(QStringLiteral("validationResults"));
    m_table->setModel(m_results);
    m_table->setEditTriggers(QAbstractItemView::NoEditTriggers);
    m_table->setSelectionBehavior(QAbstractItemView::SelectRows);
    m_table->verticalHeader()->setVisible(false);
    // Every column at its contents but the figure's, which takes what is left and wraps: the
    // verdict column stays in view at 1280×720 (rows grow to their wrapped text).
    m_table->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
    m_table->horizontalHeader()->setSectionResizeMode(ValidationResultModel::FigureColumn, QHeaderView::Stretch);
    m_table->setWordWrap(true);
    m_table->setTextElideMode(Qt::ElideNone);
    m_table->verticalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
    m_views->addTab(m_table, tr("Results"));

    auto *plots = new QWidget(m_views);
    auto *plotLayout = new QVBoxLayout(plots);
    plotLayout->setContentsMargins(0, 0, 0, 0);
    auto *selectorRow = new QHBoxLayout;
    selectorRow->addWidget(new QLabel(tr("Run:"), plots));
    m_plotSelector = new QComboBox(plots);
    m_plotSelector->setObjectName(QStringLiteral("validationPlotRun"));
    m_plotSelector->setEnabled(false);
    selectorRow->addWidget(m_plotSelector, 1);
    plotLayout->addLayout(selectorRow);
    m_plot = new ValidationPlotView(plots);
    m_plot->setImage({}, tr("Planned (solid) and measured (dotted) position, velocity and acceleration of every joint appear here after a run."));
    plotLayout->addWidget(m_plot, 1);
    m_views->addTab(plots, tr("Plots"));

    m_log = new QPlainTextEdit(m_views);
    m_log->setObjectName(QStringLiteral("validationLog"));
    m_log->setReadOnly(true);
    m_log->setMaximumBlockCount(5000);
    m_log->setPlaceholderText(tr("Progress of the run"));
    m_views->addTab(m_log, tr("Progress"));
    root->addWidget(m_views, 1);

    connect(m_run, &QPushButton::clicked, this, [this] {
        if (m_running)
            return;
        emit runRequested(m_mode->currentData().toString(), m_scurve->isChecked());
    });
    connect(m_abort, &QPushButton::clicked, this, [this] {
        if (m_running)
            emit abortRequested();
    });
    connect(m_plotSelector, &QComboBox::currentIndexChanged, this, &ValidationPage::selectRun);
}

ValidationPage::~ValidationPage() = default;

void ValidationPage::setRunning(bool running)
{
    m_running = running;
    m_run->setEnabled(!running);
    m_mode->setEnabled(!running);
    m_scurve->setEnabled(!running);
    m_abort->setEnabled(running);
}

void ValidationPage::clearResults()
{
    m_results->setRows({});
    m_runNames.clear();
    m_failingJoints.clear();
    m_failureCount = 0;
    m_plots.clear();
    m_resultDirectory.clear();
    const QSignalBlocker block(m_plotSelector);
    m_plotSelector->clear();
    m_plotSelector->setEnabled(false);
    m_plot->setImage({}, tr("No plot"));
}

void ValidationPage::showStarted(const QString &directory)
{
    clearResults();
    m_log->clear();
    setRunning(true);
    m_status->setStyleSheet({});
    m_status->setText(tr("Running… the robot homes, goes to A and moves to B. Keep the workspace clear."));
    m_directory->setText(tr("Output folder: %1").arg(QDir::toNativeSeparators(directory)));
    m_plot->setImage({}, tr("Running…"));
    m_views->setCurrentWidget(m_log);
}

void ValidationPage::appendLog(const QString &line, bool error)
{
    if (error)
        m_log->appendHtml(QStringLiteral("<span style=\"color:#ef5350\">%1</span>").arg(line.toHtmlEscaped()));
    else
        m_log->appendPlainText(line);
}

void ValidationPage::showRefused(const QString &reason)
{
    m_status->setStyleSheet(QStringLiteral("color: #ef5350;"));
    m_status->setText(tr("Validation not started: %1").arg(reason));
}

void ValidationPage::showFinished(int exitCode, const QString &message, const QString &directory)
{
    setRunning(false);
    m_directory->setText(tr("Output folder: %1").arg(QDir::toNativeSeparators(directory)));
    QString loadError;
    const bool loaded = QFile::exists(QDir(directory).filePath(QStringLiteral("summary.json")))
        && loadResults(directory, &loadError);
    QString text;
    switch (exitCode) {
    case 0: text = tr("PASS — %1").arg(message); break;
    case 1: text = tr("FAIL — %1").arg(message); break;
    default: text = tr("ERROR — %1").arg(message); break;
    }
    if (loaded && exitCode == 1)
        text += tr(" — %n failed figure(s)", nullptr, m_failureCount)
              + (m_failingJoints.isEmpty() ? QString() : tr(", failing joints: %1").arg(m_failingJoints.join(QStringLiteral(", "))));
    if (!loaded && exitCode != 2)
        text += tr(" (results not readable: %1)").arg(loadError.isEmpty() ? tr("no summary.json") : loadError);
    m_status->setStyleSheet(exitCode == 0 ? QStringLiteral("color: #66bb6a; font-weight: bold;")
                                          : QStringLiteral("color: #ef5350; font-weight: bold;"));
    m_status->setText(text);
    if (loaded)
        m_views->setCurrentWidget(m_table);
}

bool ValidationPage::loadResults(const QString &directory, QString *error)
{
    clearResults();
    auto fail = [&](const QString &why) {
        if (error)
            *error = why;
        return false;
    };
    const QDir dir(directory);
    QFile file(dir.filePath(QStringLiteral("summary.json")));
    if (!file.open(QIODevice::ReadOnly))
        return fail(tr("cannot read %1: %2").arg(file.fileName(), file.errorString()));
    QJsonParseError parseError{};
    const QJsonDocument doc = QJsonDocument::fromJson(file.readAll(), &parseError);
    if (doc.isNull() || !doc.isObject())
        return fail(tr("%1 is not JSON: %2").arg(file.fileName(), parseError.errorString()));
    const QJsonObject summary = doc.object();
    if (!summary.value(QStringLiteral("runs")).isArray() || !summary.value(QStringLiteral("pass")).isBool())
        return fail(tr("%1 is not a validation summary (no runs / pass)").arg(file.fileName()));

    std::vector<ValidationResultRow> rows;
    auto addRow = [&rows](const QString &run, const QString &item, const QString &figure, const QString &value,
                          const QString &tolerance, bool pass) { rows.push_back({run, item, figure, value, tolerance, pass}); };

    static const char *const kQuantities[3] = {"position", "velocity", "acceleration"};
    for (const QJsonValue &rv : summary.value(QStringLiteral("runs")).toArray()) {
        const QJsonObject run = rv.toObject();
        const QString name = run.value(QStringLiteral("name")).toString();
        m_runNames << name;
        for (const QJsonValue &jv : run.value(QStringLiteral("joints")).toArray()) {
            const QJsonObject joint = jv.toObject();
            const QString unit = joint.value(QStringLiteral("unit")).toString();
            for (int q = 0; q < 3; ++q) {
                const QJsonObject f = joint.value(QLatin1String(kQuantities[q])).toObject();
                const QString criterion = f.value(QStringLiteral("criterion")).toString();
                const QJsonValue value = f.value(criterion);
                const QString u = figureUnit(unit, q);
                addRow(name, joint.value(QStringLiteral("joint")).toString(),
                       QStringLiteral("%1 %2").arg(QLatin1String(kQuantities[q]), criterion),
                       value.isDouble() ? QStringLiteral("%1 %2").arg(number(value.toDouble()), u) : tr("—"),
                       QStringLiteral("%1 %2").arg(number(f.value(QStringLiteral("tolerance")).toDouble()), u),
                       f.value(QStringLiteral("pass")).toBool());
            }
        }
        for (const QJsonValue &sv : run.value(QStringLiteral("steps")).toArray()) {
            const QJsonObject step = sv.toObject();
            const QJsonValue measured = step.value(QStringLiteral("measured_s"));
            addRow(name, tr("step %1 (%2)").arg(step.value(QStringLiteral("step")).toInt()).arg(step.value(QStringLiteral("joints")).toString()),
                   tr("duration, planned %1 s").arg(step.value(QStringLiteral("planned_s")).toDouble(), 0, 'f', 3),
                   measured.isDouble() ? QStringLiteral("%1 s").arg(measured.toDouble(), 0, 'f', 3) : tr("never settled"),
                   QStringLiteral("± %1 s").arg(step.value(QStringLiteral("tolerance_s")).toDouble(), 0, 'f', 3),
                   step.value(QStringLiteral("pass")).toBool());
        }
        const QJsonObject tip = run.value(QStringLiteral("tip")).toObject();
        if (!tip.isEmpty()) {
            const QJsonValue d = tip.value(QStringLiteral("distance_mm"));
            addRow(name, tr("tip"), tr("distance to B"),
                   d.isDouble() ? QStringLiteral("%1 mm").arg(number(d.toDouble())) : tr("—"),
                   QStringLiteral("%1 mm").arg(number(tip.value(QStringLiteral("tolerance_mm")).toDouble())),
                   tip.value(QStringLiteral("pass")).toBool());
        }
        const QString aborted = run.value(QStringLiteral("aborted")).toString();
        if (!aborted.isEmpty())
            addRow(name, tr("run"), tr("aborted"), aborted, {}, false);

        QImage png(dir.filePath(name + QStringLiteral(".png")));
        m_plots.push_back(png);
    }
    m_results->setRows(std::move(rows));
    m_failingJoints.clear();
    for (const QJsonValue &j : summary.value(QStringLiteral("failing_joints")).toArray())
        m_failingJoints << j.toString();
    m_failureCount = static_cast<int>(summary.value(QStringLiteral("failures")).toArray().size());

    m_resultDirectory = directory;
    {
        const QSignalBlocker block(m_plotSelector);
        for (int i = 0; i < m_runNames.size(); ++i)
            m_plotSelector->addItem(m_plots[static_cast<std::size_t>(i)].isNull() ? tr("%1 (no plot)").arg(m_runNames[i])
                                                                                  : m_runNames[i]);
        m_plotSelector->setEnabled(!m_runNames.isEmpty());
        m_plotSelector->setCurrentIndex(m_runNames.isEmpty() ? -1 : 0);
    }
    selectRun(m_runNames.isEmpty() ? -1 : 0);
    return true;
}

void ValidationPage::selectRun(int index)
{
    if (index < 0 || index >= static_cast<int>(m_plots.size())) {
        m_plot->setImage({}, tr("No plot"));
        return;
    }
    if (m_plotSelector->currentIndex() != index) {
        const QSignalBlocker block(m_plotSelector);
        m_plotSelector->setCurrentIndex(index);
    }
    const QImage &img = m_plots[static_cast<std::size_t>(index)];
    m_plot->setImage(img, tr("%1.png is missing or unreadable in %2").arg(m_runNames[index], m_resultDirectory));
}

} // namespace sc::ui
