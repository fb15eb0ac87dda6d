#pragma once
/// \file calibration_page.h
/// The technician's "Calibration" page: the RCM, the tool offsets, the PLC watchdog and every
/// joint field, made from the configuration's schema (config_schema.h: calibrationFields() and
/// jointFields()). Each edit is checked at once by the configuration check (the refused field
/// turns red, the message says why); Save writes the file atomically with the revision + 1;
/// Apply to PLC asks the console to write the joint limits and the watchdog (applyToPlcRequested)
/// and shows the PLC's read-back (showApplyResult).

#include "sc/drivers/config.h"
#include "sc/drivers/event_log.h"

#include <QHash>
#include <QStringList>
#include <QWidget>

class QAbstractSpinBox;
class QDoubleSpinBox;
class QLabel;
class QPushButton;

namespace sc::ui {

class CalibrationPage final : public QWidget {
    Q_OBJECT
public:
    /// \a log: saves are written to it (may be null).
    explicit CalibrationPage(drivers::EventLog *log, QWidget *parent = nullptr);

    /// The configuration the page edits and the file Save writes. Discards unsaved edits.
    void setConfig(const drivers::Config &config, const QString &path);
    /// The configuration as last set or saved (not the unsaved edits).
    const drivers::Config &config() const { return m_config; }
    QString configPath() const { return m_configPath; }
    /// The configuration with the current edits (not validated).
    drivers::Config editedConfig() const;
    /// Validates the edits; marks the refused field red and shows the message. True when valid.
    bool validateEdits();
    /// Saves the edits (revision + 1). False with the message shown when refused or not written.
    bool save();
    /// Validates the edits and emits applyToPlcRequested. False when refused.
    bool applyToPlc();
    /// The outcome of an apply (PLC write and read-back).
    void showApplyResult(bool ok, const QString &text);

    /// A field by its configuration key, e.g. "robot.joints.q2.soft_max_mm", "robot.rcm_mm[0]",
    /// "robot.tools.endoscope.offset_m_mm", "plc.watchdog_ms" (also its objectName). Null if none.
    QDoubleSpinBox *field(const QString &key) const { return m_fields.value(key); }
    /// Every field's key in Tab order.
    QStringList keys() const { return m_fieldOrder; }
    QPushButton *saveButton() const { return m_saveButton; }   ///< "saveButton"
    QPushButton *applyButton() const { return m_applyButton; } ///< "applyButton"
    QPushButton *revertButton() const { return m_revertButton; } ///< "revertButton"
    QLabel *message() const { return m_message; }              ///< "calibrationMessage"

signals:
    /// Write the joint limits and watchdog of \a config to the PLC (then call showApplyResult).
    void applyToPlcRequested(const sc::drivers::Config &config);
    /// \a config was written to configPath() with its new revision.
    void configSaved(const sc::drivers::Config &config);

private:
    QWidget *buildGeometry(QWidget *parent);
    QWidget *buildJoints(QWidget *parent);
    QDoubleSpinBox *addField(const QString &key, double min, double max, int decimals, const QString &unit, QWidget *parent);
    void loadFields();
    void markInvalid(const QString &key);
    void clearFieldErrors();
    void showMessage(const QString &text, bool error);

    drivers::EventLog *m_log;
    drivers::Config m_config;
    QString m_configPath;
    QHash<QString, QDoubleSpinBox *> m_fields;
    QStringList m_fieldOrder;
    QPushButton *m_saveButton = nullptr;
    QPushButton *m_applyButton = nullptr;
    QPushButton *m_revertButton = nullptr;
    QLabel *m_message = nullptr;
    QLabel *m_revisionLabel = nullptr;
    bool m_loading = false;
};

} // namespace sc::ui
