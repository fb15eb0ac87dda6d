// Instrument wrist ranges (ICD-PICO): validation, conversion to and from the ICD counts, clamping.
#include "sc/core/wrist.h"

#include <QTest>

#include <cmath>
#include <limits>
#include <numbers>

using namespace sc::core;

namespace {
constexpr double kPi = std::numbers::pi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
double deg(double d) { return d * kPi / 180.0; }
} // namespace

Q_DECLARE_METATYPE(sc::core::WristStatus)

class TestWrist : public QObject {
    Q_OBJECT
private slots:
    void validate_data()
    {
        QTest::addColumn<double>("roll");
        QTest::addColumn<double>("pitch");
        QTest::addColumn<double>("yaw");
        QTest::addColumn<double>("grip");
        QTest::addColumn<WristStatus>("status");
        QTest::newRow("neutral") << 0.0 << 0.0 << 0.0 << 0.0 << WristStatus::Ok;
        QTest::newRow("all at bounds") << kPi << -kPi / 2 << kPi / 2 << 1.0 << WristStatus::Ok;
        QTest::newRow("other bounds") << -kPi << kPi / 2 << -kPi / 2 << 0.0 << WristStatus::Ok;
        QTest::newRow("roll 181") << deg(181) << 0.0 << 0.0 << 0.5 << WristStatus::RollOutOfRange;
        QTest::newRow("roll -181") << deg(-181) << 0.0 << 0.0 << 0.5 << WristStatus::RollOutOfRange;
        QTest::newRow("pitch 91") << 0.0 << deg(91) << 0.0 << 0.5 << WristStatus::PitchOutOfRange;
        QTest::newRow("yaw -91") << 0.0 << 0.0 << deg(-91) << 0.5 << WristStatus::YawOutOfRange;
        QTest::newRow("grip 1.01") << 0.0 << 0.0 << 0.0 << 1.01 << WristStatus::GripOutOfRange;
        QTest::newRow("grip -0.01") << 0.0 << 0.0 << 0.0 << -0.01 << WristStatus::GripOutOfRange;
        QTest::newRow("NaN yaw") << 0.0 << 0.0 << kNaN << 0.5 << WristStatus::InvalidInput;
        QTest::newRow("inf grip") << 0.0 << 0.0 << 0.0 << kInf << WristStatus::InvalidInput;
        QTest::newRow("NaN wins over range") << deg(300) << kNaN << 0.0 << 0.5 << WristStatus::InvalidInput;
    }
    void validate()
    {
        QFETCH(double, roll);
        QFETCH(double, pitch);
        QFETCH(double, yaw);
        QFETCH(double, grip);
        QFETCH(WristStatus, status);
        const WristPose pose{roll, pitch, yaw, grip};
        QCOMPARE(sc::core::validate(pose), status);
        WristCounts c{1, 2, 3, 4};
        QCOMPARE(toCounts(pose, c), status);
        if (status != WristStatus::Ok) {
            QCOMPARE(c.rollMdeg, 1); // untouched on error
            QCOMPARE(c.gripPermille, 4);
        }
        QVERIFY(std::string(describe(status)).size() > 1);
    }

    void counts_data()
    {
        QTest::addColumn<double>("rollDeg");
        QTest::addColumn<double>("pitchDeg");
        QTest::addColumn<double>("yawDeg");
        QTest::addColumn<double>("grip");
        QTest::addColumn<int>("roll");
        QTest::addColumn<int>("pitch");
        QTest::addColumn<int>("yaw");
        QTest::addColumn<int>("permille");
        QTest::newRow("bounds") << 180.0 << -90.0 << 90.0 << 1.0 << 180000 << -90000 << 90000 << 1000;
        QTest::newRow("rounds to nearest") << 12.3456 << -0.0004 << 0.0006 << 0.4996 << 12346 << 0 << 1 << 500;
        QTest::newRow("negative half") << -45.0005 << 0.0 << 0.0 << 0.0004 << -45001 << 0 << 0 << 0;
    }
    void counts()
    {
        QFETCH(double, rollDeg);
        QFETCH(double, pitchDeg);
        QFETCH(double, yawDeg);
        QFETCH(double, grip);
        QFETCH(int, roll);
        QFETCH(int, pitch);
        QFETCH(int, yaw);
        QFETCH(int, permille);
        WristCounts c;
        QCOMPARE(toCounts({deg(rollDeg), deg(pitchDeg), deg(yawDeg), grip}, c), WristStatus::Ok);
        QCOMPARE(c.rollMdeg, roll);
        QCOMPARE(c.pitchMdeg, pitch);
        QCOMPARE(c.yawMdeg, yaw);
        QCOMPARE(c.gripPermille, permille);
        const WristPose back = fromCounts(c);
        QVERIFY(std::abs(back.roll - deg(roll / 1000.0)) < 1e-12);
        QVERIFY(std::abs(back.grip - permille / 1000.0) < 1e-15);
        WristCounts again;
        QCOMPARE(toCounts(back, again), WristStatus::Ok);
        QCOMPARE(again.rollMdeg, c.rollMdeg);
        QCOMPARE(again.pitchMdeg, c.pitchMdeg);
        QCOMPARE(again.yawMdeg, c.yawMdeg);
        QCOMPARE(again.gripPermille, c.gripPermille);
    }

    void everyCountRoundTrips()
    {
        for (std::int32_t m = -180000; m <= 180000; m += 7) {
            WristCounts c{m, m / 2, -m / 2, (m + 180000) / 360};
            WristCounts back;
            QCOMPARE(toCounts(fromCounts(c), back), WristStatus::Ok);
            QCOMPARE(back.rollMdeg, c.rollMdeg);
            QCOMPARE(back.pitchMdeg, c.pitchMdeg);
            QCOMPARE(back.yawMdeg, c.yawMdeg);
            QCOMPARE(back.gripPermille, c.gripPermille);
        }
    }

    void fromCountsKeepsTelemetryAsIs()
    {
        const WristPose p = fromCounts({200000, 0, 0, 1200});
        QVERIFY(std::abs(p.roll - deg(200)) < 1e-12);
        QCOMPARE(sc::core::validate(p), WristStatus::RollOutOfRange);
    }

    void clampToRange()
    {
        const WristPose c = sc::core::clampToRange({deg(200), -kInf, kNaN, 1.5});
        QCOMPARE(c.roll, kPi);
        QCOMPARE(c.pitch, -kPi / 2);
        QCOMPARE(c.yaw, 0.0);
        QCOMPARE(c.grip, 1.0);
        QCOMPARE(sc::core::validate(c), WristStatus::Ok);
        const WristPose inside{0.1, -0.2, 0.3, 0.4};
        const WristPose same = sc::core::clampToRange(inside);
        QCOMPARE(same.roll, 0.1);
        QCOMPARE(same.pitch, -0.2);
        QCOMPARE(same.yaw, 0.3);
        QCOMPARE(same.grip, 0.4);
        QCOMPARE(sc::core::clampToRange({0, 0, 0, -0.5}).grip, 0.0);
    }
};

QTEST_APPLESS_MAIN(TestWrist)
#include "tst_wrist.moc"
