#include "sc/ui/technician/calibration_page.h"

#include "repolish.h"
#include "sc/drivers/config_schema.h"

#include <QDoubleSpinBox>
#include <QFileInfo>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QJsonObject>
#include <QLabel>
#include <QPushButton>
#include <QScrollArea>
#include <QVBoxLayout>

#include <cstring>

namespace sc::ui {
namespace {

const char *const kAxisNames[3] = {"q1", "q2", "q3"};

QString jointKey(int axis, const drivers::JointFieldSpec &f)
{
    return QStringLiteral("robot.joints.%1.%2").arg(QString::fromLatin1(kAxisNames[axis]), drivers::jointFieldKey(axis, f));
}

/// The value a field shows for \a si: what the spin box rounds it to.
double shown(const QDoubleSpinBox *f, double si, double scale)
{
    return QString::number(si / scale, 'f', f->decimals()).toDouble();
}

/// Takes the field's value into \a si unless it still shows \a si: an unchanged field keeps the
/// exact value of the file (the spin boxes round to their decimals).
void take(const QDoubleSpinBox *f, double &si, double scale)
{
    if (f && f->value() != shown(f, si, scale))
        si = f->value() * scale;
}

} // namespace

CalibrationPage::CalibrationPage(drivers::EventLog *log, QWidget *parent)
    : QWidget(parent), m_log(log), m_config(drivers::ConfigStore::defaults())
{
    setObjectName(QStringLiteral("calibrationPage"));
    auto *layout = new QVBoxLayout(this);
    auto *scroll = new QScrollArea(this);
    scroll->setWidgetResizable(true);
    scroll->setFrameShape(QFrame::NoFrame);
    auto *content = new QWidget(scroll);
    auto *contentLayout = new QVBoxLayout(content);
    contentLayout->addWidget(buildGeometry(content));
    contentLayout->addWidget(buildJoints(content));
    contentLayout->addStretch();
    scroll->setWidget(content);
    layout->addWidget(scroll, 1);

    m_message = new QLabel(this);
    m_message->setObjectName(QStringLiteral("calibrationMessage"));
    m_message->setWordWrap(true);
    m_message->setProperty("error", false);
    m_message->setTextInteractionFlags(Qt::TextSelectableByMouse);
    layout->addWidget(m_message);

    auto *buttons = new QHBoxLayout;
    m_revisionLabel = new QLabel(this);
    buttons->addWidget(m_revisionLabel, 1);
    m_revertButton = new QPushButton(tr("Re&vert"), this);
    m_revertButton->setObjectName(QStringLiteral("revertButton"));
    m_saveButton = new QPushButton(tr("&Save"), this);
    m_saveButton->setObjectName(QStringLiteral("saveButton"));
    m_applyButton = new QPushButton(tr("Apply to P&LC"), this);
    m_applyButton->setObjectName(QStringLiteral("applyButton"));
    buttons->addWidget(m_revertButton);
    buttons->addWidget(m_saveButton);
    buttons->addWidget(m_applyButton);
    layout->addLayout(buttons);

    connect(m_revertButton, &QPushButton::clicked, this, [this] {
        loadFields();
        showMessage(tr("Edits discarded: showing revision %1.").arg(m_config.revision), false);
    });
    connect(m_saveButton, &QPushButton::clicked, this, [this] { save(); });
    connect(m_applyButton, &QPushButton::clicked, this, [this] { applyToPlc(); });
    loadFields();
}

QDoubleSpinBox *CalibrationPage::addField(const QString &key, double min, double max, int decimals, const QString &unit,
                                          QWidget *parent)
{
    auto *box = new QDoubleSpinBox(parent);
    box->setObjectName(key);
    box->setRange(min, max);
    box->setDecimals(decimals);
    // The unit is in the row and column labels; the tool tip and the accessible name give it too.
    box->setAccessibleName(QStringLiteral("%1 [%2]").arg(key, unit));
    box->setToolTip(QStringLiteral("%1 [%2]").arg(key, unit));
    box->setMinimumWidth(110);
    box->setProperty("invalid", false);
    m_fields.insert(key, box);
    m_fieldOrder << key;
    connect(box, &QDoubleSpinBox::valueChanged, this, [this] {
        if (!m_loading)
            validateEdits();
    });
    return box;
}

QWidget *CalibrationPage::buildGeometry(QWidget *parent)
{
    // One row per quantity, its unit in the row's label and each field named beside it: the
    // numbers carry no suffix, and the rows share no columns, so that the form fits 1280×720.
    auto *geometry = new QGroupBox(tr("Geometry"), parent);
    auto *g = new QVBoxLayout(geometry);
    QHBoxLayout *row = nullptr;
    const char *rowName = nullptr;
    for (const drivers::CalibrationFieldSpec &f : drivers::calibrationFields()) {
        if (!rowName || std::strcmp(rowName, f.row) != 0) {
            if (row)
                row->addStretch(1);
            rowName = f.row;
            row = new QHBoxLayout;
            g->addLayout(row);
            auto *label = new QLabel(tr("%1 (%2)").arg(tr(f.row), QLatin1String(f.unit)), geometry);
            label->setMinimumWidth(label->sizeHint().width());
            row->addWidget(label);
        }
        if (*f.caption)
            row->addWidget(new QLabel(tr(f.caption), geometry));
        row->addWidget(addField(QLatin1String(f.key), f.min, f.max, f.decimals, QLatin1String(f.unit), geometry));
    }
    if (row)
        row->addStretch(1);
    return geometry;
}

QWidget *CalibrationPage::buildJoints(QWidget *parent)
{
    auto *joints = new QGroupBox(tr("Joints, as in the configuration file"), parent);
    auto *j = new QGridLayout(joints);
    const std::span<const drivers::JointFieldSpec> fields = drivers::jointFields();
    // The columns carry the unit of the axis (deg, mm), the rows the time derivative (/s, /s², /s³).
    for (int i = 0; i < 3; ++i) {
        auto *head = new QLabel(QStringLiteral("%1 (%2)").arg(QString::fromLatin1(kAxisNames[i]), i == 0 ? tr("deg") : tr("mm")), joints);
        head->setProperty("role", QStringLiteral("heading"));
        head->setAlignment(Qt::AlignCenter);
        j->addWidget(head, 0, i + 1);
    }
    for (std::size_t r = 0; r < fields.size(); ++r) {
        const QString rate = drivers::jointFieldUnit(1, fields[r]).mid(2); // "mm/s²" → "/s²"
        const QString label = rate.isEmpty() ? tr(fields[r].label) : tr("%1 (per %2)").arg(tr(fields[r].label), rate.mid(1));
        j->addWidget(new QLabel(label, joints), static_cast<int>(r) + 1, 0);
    }
    // Column by column, so that Tab walks one joint at a time.
    for (int i = 0; i < 3; ++i) {
        for (std::size_t r = 0; r < fields.size(); ++r) {
            const drivers::JointFieldSpec &q = fields[r];
            const double range = i == 0 ? q.angularSpan : q.linearSpan;
            j->addWidget(addField(jointKey(i, q), q.signedValue ? -range : 0.0, range, 3, drivers::jointFieldUnit(i, q), joints),
                         static_cast<int>(r) + 1, i + 1);
        }
    }
    j->setColumnStretch(4, 1);
    return joints;
}

void CalibrationPage::loadFields()
{
    m_loading = true;
    for (const drivers::CalibrationFieldSpec &f : drivers::calibrationFields())
        m_fields.value(QLatin1String(f.key))->setValue(f.get(m_config) / f.scale);
    for (int i = 0; i < 3; ++i) {
        const core::JointLimits &l = m_config.robot.joints[static_cast<std::size_t>(i)];
        for (const drivers::JointFieldSpec &f : drivers::jointFields())
            m_fields.value(jointKey(i, f))->setValue(l.*f.member / drivers::jointFieldScale(i));
    }
    m_loading = false;
    clearFieldErrors();
    m_revisionLabel->setText(tr("Revision %1 — %2").arg(m_config.revision).arg(m_configPath.isEmpty() ? tr("no file") : m_configPath));
}

drivers::Config CalibrationPage::editedConfig() const
{
    drivers::Config c = m_config;
    for (const drivers::CalibrationFieldSpec &f : drivers::calibrationFields()) {
        double si = f.get(c);
        take(m_fields.value(QLatin1String(f.key)), si, f.scale);
        f.set(c, si);
    }
    for (int i = 0; i < 3; ++i) {
        core::JointLimits &l = c.robot.joints[static_cast<std::size_t>(i)];
        for (const drivers::JointFieldSpec &f : drivers::jointFields())
            take(m_fields.value(jointKey(i, f)), l.*f.member, drivers::jointFieldScale(i));
    }
    return c;
}

void CalibrationPage::markInvalid(const QString &key)
{
    if (QDoubleSpinBox *f = m_fields.value(key)) {
        f->setProperty("invalid", true);
        repolish(f);
    }
}

void CalibrationPage::clearFieldErrors()
{
    for (QDoubleSpinBox *f : std::as_const(m_fields)) {
        if (f->property("invalid").toBool()) {
            f->setProperty("invalid", false);
            repolish(f);
        }
    }
}

void CalibrationPage::showMessage(const QString &text, bool error)
{
    m_message->setText(text);
    m_message->setProperty("error", error);
    repolish(m_message);
}

bool CalibrationPage::validateEdits()
{
    clearFieldErrors();
    const auto error = drivers::ConfigStore::validate(editedConfig());
    if (!error) {
        showMessage(QString(), false);
        return true;
    }
    markInvalid(error->key);
    showMessage(tr("Refused: %1").arg(error->message()), true);
    return false;
}

void CalibrationPage::setConfig(const drivers::Config &config, const QString &path)
{
    m_config = config;
    m_configPath = path;
    loadFields();
    showMessage(QString(), false);
}

bool CalibrationPage::save()
{
    if (!validateEdits())
        return false;
    if (m_configPath.isEmpty()) {
        showMessage(tr("Not saved: no configuration file is set."), true);
        return false;
    }
    drivers::Config c = editedConfig();
    c.revision = m_config.revision + 1;
    if (const auto error = drivers::ConfigStore::save(m_configPath, c)) {
        markInvalid(error->key);
        showMessage(tr("Not saved: %1").arg(error->message()), true);
        return false;
    }
    m_config = c;
    loadFields();
    showMessage(tr("Saved revision %1 to %2 (previous version kept as %3.prev).")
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

bool CalibrationPage::applyToPlc()
{
    if (!validateEdits())
        return false;
    showMessage(tr("Sending the joint limits and watchdog to the PLC…"), false);
    emit applyToPlcRequested(editedConfig());
    return true;
}

void CalibrationPage::showApplyResult(bool ok, const QString &text)
{
    showMessage(ok ? tr("PLC parameters written and read back: %1").arg(text) : tr("PLC parameters NOT applied: %1").arg(text), !ok);
}

} // namespace sc::ui
