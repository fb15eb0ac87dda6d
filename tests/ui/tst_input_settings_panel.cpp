// The input settings panel and the on-screen jog pad, offscreen: edits change settings(), a
// button cannot be assigned twice, the live view shows raw and mapped values.
#include "sc/drivers/keyboard_jog_input.h"
#include "sc/drivers/scripted_input.h"
#include "sc/ui/technician/input_settings_panel.h"
#include "sc/ui/technician/jog_pad.h"
#include "sc/ui/main_window.h"

#include <QApplication>
#include <QCheckBox>
#include <QComboBox>
#include <QDir>
#include <QDoubleSpinBox>
#include <QPushButton>
#include <QSignalSpy>
#include <QTest>

using sc::drivers::InputSample;
using sc::drivers::InputSettings;
using sc::drivers::JogAction;
using sc::drivers::KeyboardJogInput;
using sc::ui::InputSettingsPanel;
using sc::ui::JogPad;

class TestInputSettingsPanel : public QObject {
    Q_OBJECT

private slots:
    void editsChangeSettings()
    {
        InputSettingsPanel panel;
        QSignalSpy changed(&panel, &InputSettingsPanel::settingsChanged);
        const InputSettings defaults = panel.settings();
        QCOMPARE(defaults.fullScale, 350.0);
        QCOMPARE(panel.fullScaleEdit()->value(), 350.0);

        panel.fullScaleEdit()->setValue(500.0);
        QCOMPARE(panel.settings().fullScale, 500.0);
        panel.deadBandEdit()->setValue(0.12);
        QCOMPARE(panel.settings().deadBand, 0.12);
        panel.axisMapEdit(1)->setCurrentIndex(panel.axisMapEdit(1)->findData(2));
        panel.axisMapEdit(2)->setCurrentIndex(panel.axisMapEdit(2)->findData(1));
        QCOMPARE(panel.settings().axisMap, (std::array<int, 6>{0, 2, 1, 3, 4, 5}));
        panel.axisInvertEdit(5)->setChecked(true);
        QVERIFY(panel.settings().axisInvert[5]);
        panel.dominantAxisEdit()->setChecked(true);
        QVERIFY(panel.settings().dominantAxis);
        panel.estopButtonEdit()->setCurrentIndex(panel.estopButtonEdit()->findData(5));
        QCOMPARE(panel.settings().estopButton, 5);
        QCOMPARE(changed.size(), 7);
        QCOMPARE(changed.last().at(0).value<InputSettings>().estopButton, 5);

        QSignalSpy apply(&panel, &InputSettingsPanel::applyRequested);
        QTest::mouseClick(panel.applyButton(), Qt::LeftButton);
        QCOMPARE(apply.size(), 1);
        QCOMPARE(apply.first().at(0).value<InputSettings>().fullScale, 500.0);

        QTest::mouseClick(panel.revertButton(), Qt::LeftButton); // back to the last setSettings()
        QCOMPARE(panel.settings().fullScale, defaults.fullScale);
        QCOMPARE(panel.settings().estopButton, defaults.estopButton);
    }

    void duplicateButtonRefused()
    {
        InputSettingsPanel panel;
        QSignalSpy changed(&panel, &InputSettingsPanel::settingsChanged);
        QCOMPARE(panel.settings().clutchButton, 0);
        QCOMPARE(panel.settings().gripButton, 1);
        // Grip onto the clutch's button: refused, the combo goes back.
        panel.gripButtonEdit()->setCurrentIndex(panel.gripButtonEdit()->findData(0));
        QCOMPARE(panel.settings().gripButton, 1);
        QCOMPARE(panel.gripButtonEdit()->currentData().toInt(), 1);
        QVERIFY2(panel.message().contains(QStringLiteral("already the clutch")), qPrintable(panel.message()));
        QCOMPARE(changed.size(), 0);
        // E-stop onto grip's: refused too. "None" twice is fine.
        panel.estopButtonEdit()->setCurrentIndex(panel.estopButtonEdit()->findData(1));
        QCOMPARE(panel.settings().estopButton, -1);
        panel.gripButtonEdit()->setCurrentIndex(panel.gripButtonEdit()->findData(-1));
        QCOMPARE(panel.settings().gripButton, -1);
        QCOMPARE(panel.settings().estopButton, -1);
        // Now button 1 is free.
        panel.estopButtonEdit()->setCurrentIndex(panel.estopButtonEdit()->findData(1));
        QCOMPARE(panel.settings().estopButton, 1);
        QCOMPARE(changed.size(), 2);

        InputSettings bad;
        bad.gripButton = bad.clutchButton;
        const InputSettings before = panel.settings();
        QVERIFY(!panel.setSettings(bad));
        QVERIFY(panel.message().contains(QStringLiteral("both")));
        QCOMPARE(panel.settings().gripButton, before.gripButton);
        bad = InputSettings{};
        bad.axisMap[3] = 7;
        QVERIFY(!panel.setSettings(bad));
    }

    void setSettingsShowsValues()
    {
        InputSettingsPanel panel;
        InputSettings s;
        s.fullScale = 420.0;
        s.deadBand = 0.2;
        s.axisMap = {5, 4, 3, 2, 1, 0};
        s.axisInvert = {true, false, true, false, true, false};
        s.dominantAxis = true;
        s.clutchButton = 3;
        s.gripButton = -1;
        s.estopButton = 0;
        QVERIFY(panel.setSettings(s));
        QCOMPARE(panel.fullScaleEdit()->value(), 420.0);
        QCOMPARE(panel.deadBandEdit()->value(), 0.2);
        QCOMPARE(panel.axisMapEdit(0)->currentData().toInt(), 5);
        QVERIFY(panel.axisInvertEdit(2)->isChecked());
        QCOMPARE(panel.clutchButtonEdit()->currentData().toInt(), 3);
        QCOMPARE(panel.gripButtonEdit()->currentData().toInt(), -1);
        const InputSettings back = panel.settings();
        QCOMPARE(back.axisMap, s.axisMap);
        QCOMPARE(back.axisInvert, s.axisInvert);
        QCOMPARE(back.estopButton, 0);
    }

    void liveViewShowsRawAndMapped()
    {
        qApp->setStyleSheet(sc::ui::consoleStyleSheet()); // as in the console, for the screenshot
        InputSettingsPanel panel;
        InputSettings s;
        s.deadBand = 0.0;
        s.axisMap = {1, 0, 2, 3, 4, 5};
        s.axisInvert[0] = true;
        QVERIFY(panel.setSettings(s));
        KeyboardJogInput jog;
        panel.setSource(&jog);
        panel.resize(900, 800);
        panel.show();
        QVERIFY(QTest::qWaitForWindowExposed(&panel));

        jog.setDeflection(0.5);
        jog.keyPressed(Qt::Key_W);     // +y 0.5
        jog.keyPressed(Qt::Key_Space); // clutch, button 0
        QTRY_COMPARE(panel.rawBarValue(1), 0.5);
        QCOMPARE(panel.rawBarValue(0), 0.0);
        QTRY_COMPARE(panel.mappedBarValue(0), -0.5); // output x takes device y, inverted
        QCOMPARE(panel.mappedBarValue(1), 0.0);
        QTRY_VERIFY(panel.buttonIndicatorLit(0));
        QVERIFY(!panel.buttonIndicatorLit(1));

        // Mapping follows the edits live.
        panel.axisInvertEdit(0)->setChecked(false);
        QTRY_COMPARE(panel.mappedBarValue(0), 0.5);

        const QString dir = QStringLiteral(SURGEON_TEST_ARTIFACTS);
        QDir().mkpath(dir);
        QVERIFY(panel.grab().save(dir + QStringLiteral("/input_settings.png")));

        jog.releaseAll();
        QTRY_COMPARE(panel.rawBarValue(1), 0.0);
        QTRY_VERIFY(!panel.buttonIndicatorLit(0));
        panel.setSource(nullptr);
    }

    void jogPadDrivesKeyboardJog()
    {
        KeyboardJogInput jog;
        JogPad pad;
        pad.setInput(&jog);
        pad.show();
        QVERIFY(QTest::qWaitForWindowExposed(&pad));
        QPushButton *xPlus = pad.button(JogAction::XPlus);
        QVERIFY(xPlus);
        QVERIFY(xPlus->minimumHeight() >= 60); // large controls

        QTest::mousePress(xPlus, Qt::LeftButton);
        QCOMPARE(jog.latest().axes[0], 0.5);
        QTest::mouseRelease(xPlus, Qt::LeftButton);
        QCOMPARE(jog.latest().axes[0], 0.0);

        pad.deflectionEdit()->setValue(0.25);
        QTest::mousePress(pad.button(JogAction::RzMinus), Qt::LeftButton);
        QCOMPARE(jog.latest().axes[5], -0.25);
        QTest::mouseRelease(pad.button(JogAction::RzMinus), Qt::LeftButton);

        QTest::mouseClick(pad.button(JogAction::Clutch), Qt::LeftButton); // latches
        QVERIFY(jog.latest().button(0));
        QTest::mousePress(pad.button(JogAction::ZPlus), Qt::LeftButton);
        QCOMPARE(jog.latest().axes[2], 0.25);
        QVERIFY(jog.latest().button(0));

        pad.hide(); // hiding releases everything, clutch included
        QVERIFY(jog.latest().isNeutral());
        QCOMPARE(jog.latest().buttons, 0U);
        QVERIFY(!pad.button(JogAction::Clutch)->isChecked());
    }
};

QTEST_MAIN(TestInputSettingsPanel)
#include "tst_input_settings_panel.moc"
