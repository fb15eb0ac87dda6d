#pragma once
/// \file input_settings_panel.h
/// Edits sc::drivers::InputSettings with a live view of the input (raw and mapped axes, buttons).
/// Saving is the embedder's job: connect applyRequested to ConfigStore::save (and, for a
/// SpaceMouseInput, call setFullScale() with the new full scale).

#include "sc/drivers/input.h"

#include <QPointer>
#include <QWidget>

#include <array>

class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QPushButton;
class QTimer;

namespace sc::ui {

class AxisBar;

class InputSettingsPanel final : public QWidget {
    Q_OBJECT
public:
    explicit InputSettingsPanel(QWidget *parent = nullptr);

    /// The settings as currently edited.
    drivers::InputSettings settings() const;
    /// Shows \a settings and makes them the "revert" point. Refused (returns false, message() says
    /// why, nothing changes) when a button is assigned to two functions, a button is outside
    /// -1..31, an axis map entry is outside 0..5, the full scale is not > 0 or the dead band is
    /// outside 0..0.5.
    bool setSettings(const drivers::InputSettings &settings);

    /// Live view from \a source (not owned; nullptr detaches). Its samples are shown raw and
    /// mapped with the edited settings, refreshed at most 30 times a second while visible.
    void setSource(drivers::InputSource *source);
    /// Shows one sample (as a source would deliver it).
    void showSample(const drivers::InputSample &raw);

    /// The last refusal or status message shown under the buttons ("" when none).
    QString message() const;

    // Widgets, for the embedding screen and for tests.
    QDoubleSpinBox *fullScaleEdit() const { return m_fullScale; }
    QDoubleSpinBox *deadBandEdit() const { return m_deadBand; }
    QComboBox *axisMapEdit(int axis) const { return m_map.at(axis); }
    QCheckBox *axisInvertEdit(int axis) const { return m_invert.at(axis); }
    QCheckBox *dominantAxisEdit() const { return m_dominant; }
    QComboBox *clutchButtonEdit() const { return m_clutch; }
    QComboBox *gripButtonEdit() const { return m_grip; }
    QComboBox *estopButtonEdit() const { return m_estop; }
    QPushButton *applyButton() const { return m_apply; }
    QPushButton *revertButton() const { return m_revert; }
    /// Values the bars show (normalised, ±1): device axis \a axis raw, output axis mapped.
    double rawBarValue(int axis) const;
    double mappedBarValue(int axis) const;
    /// Whether the indicator of button \a n (0..7) shows it held.
    bool buttonIndicatorLit(int n) const;

    static constexpr int kIndicatedButtons = 8;

signals:
    /// Every accepted edit.
    void settingsChanged(const sc::drivers::InputSettings &settings);
    /// "Apply" pressed: the embedder validates and saves.
    void applyRequested(const sc::drivers::InputSettings &settings);

private:
    void buildUi();
    void loadWidgets(const drivers::InputSettings &s);
    void onEdited();
    void onButtonEdited(QComboBox *edited);
    void refresh();
    void setMessage(const QString &text);
    static int comboButton(const QComboBox *box);

    drivers::InputSettings m_settings;   // what the widgets show
    drivers::InputSettings m_revertTo;
    drivers::InputSample m_lastRaw;
    bool m_dirty = false;
    QPointer<drivers::InputSource> m_source;
    QMetaObject::Connection m_sourceConnection;

    QDoubleSpinBox *m_fullScale = nullptr;
    QDoubleSpinBox *m_deadBand = nullptr;
    std::array<QComboBox *, 6> m_map{};
    std::array<QCheckBox *, 6> m_invert{};
    std::array<AxisBar *, 6> m_rawBars{};
    std::array<AxisBar *, 6> m_mappedBars{};
    QCheckBox *m_dominant = nullptr;
    QComboBox *m_clutch = nullptr;
    QComboBox *m_grip = nullptr;
    QComboBox *m_estop = nullptr;
    std::array<QLabel *, kIndicatedButtons> m_indicators{};
    QLabel *m_sourceLabel = nullptr;
    QLabel *m_message = nullptr;
    QPushButton *m_apply = nullptr;
    QPushButton *m_revert = nullptr;
    QTimer *m_refreshTimer = nullptr;
    bool m_loading = false;
};

} // namespace sc::ui
