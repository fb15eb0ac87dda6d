// The system state machine, table-driven: every request in every state, accepted or refused,
// and every observation-driven transition.
#include "sc/core/supervisor.h"

#include <QTest>

#include <cmath>

using namespace sc::core;

Q_DECLARE_METATYPE(SystemState)
Q_DECLARE_METATYPE(Request)
Q_DECLARE_METATYPE(Command)
Q_DECLARE_METATYPE(FaultReason)

namespace {

SupervisorInputs nominal()
{
    SupervisorInputs in;
    in.plcLinkUp = true;
    in.picoLinkUp = true;
    return in;
}

/// Drives a fresh supervisor into \a target through the same requests and observations as the
/// real loop; t advances 10 ms per step.
Supervisor driveTo(SystemState target, double &t, const SupervisorParams &params = {})
{
    Supervisor s(params);
    SupervisorInputs in = nominal();
    auto step = [&](const SupervisorInputs &i) { t += 0.01; s.update(i, t); };
    if (target == SystemState::Disconnected)
        return s;
    if (target == SystemState::EStop) {
        s.request(Request::EStop, in, t);
        return s;
    }
    step(in);
    if (target == SystemState::Connected)
        return s;
    s.request(Request::Enable, in, t);
    in.drivesEnabled = true;
    step(in);
    if (target == SystemState::Enabled)
        return s;
    s.request(Request::Home, in, t);
    if (target == SystemState::Homing)
        return s;
    in.homing = true;
    step(in);
    in.homing = false;
    in.allHomed = true;
    step(in);
    if (target == SystemState::Ready)
        return s;
    if (target == SystemState::Teleoperation) {
        s.request(Request::EngageTeleop, in, t);
        in.streaming = true;
        step(in);
        return s;
    }
    if (target == SystemState::Moving) {
        s.request(Request::StartMove, in, t);
        in.busy = true;
        step(in);
        return s;
    }
    in.plcFault = true;
    in.plcFaultCode = 2;
    step(in);
    return s; // Fault
}

SupervisorInputs inputsFor(SystemState s)
{
    SupervisorInputs in = nominal();
    const bool powered = s == SystemState::Enabled || s == SystemState::Homing || s == SystemState::Ready
                      || s == SystemState::Teleoperation || s == SystemState::Moving;
    in.drivesEnabled = powered;
    in.allHomed = s == SystemState::Ready || s == SystemState::Teleoperation || s == SystemState::Moving;
    in.homing = s == SystemState::Homing;
    in.busy = s == SystemState::Homing || s == SystemState::Moving;
    in.streaming = s == SystemState::Teleoperation;
    in.plcFault = s == SystemState::Fault;
    return in;
}

constexpr SystemState kStates[] = {SystemState::Disconnected, SystemState::Connected, SystemState::Enabled,
                                   SystemState::Homing, SystemState::Ready, SystemState::Teleoperation,
                                   SystemState::Moving, SystemState::Fault, SystemState::EStop};
constexpr Request kRequests[] = {Request::Enable, Request::Disable, Request::Home, Request::EngageTeleop,
                                 Request::DisengageTeleop, Request::StartMove, Request::ResetFault,
                                 Request::EStop, Request::ResetEStop};

} // namespace

class TestSupervisor : public QObject {
    Q_OBJECT
private slots:
    void everyStateIsReachable()
    {
        for (SystemState s : kStates) {
            double t = 0;
            QCOMPARE(driveTo(s, t).state(), s);
        }
    }

    void requestInEveryState_data()
    {
        QTest::addColumn<SystemState>("from");
        QTest::addColumn<Request>("request");
        QTest::addColumn<bool>("accepted");
        QTest::addColumn<SystemState>("to");
        QTest::addColumn<Command>("command");
        // Expected outcome of each request, per state; anything not listed is refused.
        struct Allowed { Request r; SystemState from; SystemState to; Command c; };
        const Allowed allowed[] = {
            {Request::Enable, SystemState::Connected, SystemState::Connected, Command::Enable},
            {Request::Disable, SystemState::Enabled, SystemState::Connected, Command::Disable},
            {Request::Disable, SystemState::Homing, SystemState::Connected, Command::Disable},
            {Request::Disable, SystemState::Ready, SystemState::Connected, Command::Disable},
            {Request::Disable, SystemState::Teleoperation, SystemState::Connected, Command::Disable},
            {Request::Disable, SystemState::Moving, SystemState::Connected, Command::Disable},
            {Request::Disable, SystemState::Fault, SystemState::Fault, Command::Disable}, // drives off, still latched
            {Request::Home, SystemState::Enabled, SystemState::Homing, Command::Home},
            {Request::EngageTeleop, SystemState::Ready, SystemState::Teleoperation, Command::StartStreaming},
            {Request::DisengageTeleop, SystemState::Teleoperation, SystemState::Ready, Command::StopStreaming},
            {Request::StartMove, SystemState::Ready, SystemState::Moving, Command::Move},
            {Request::Home, SystemState::Ready, SystemState::Homing, Command::Home},
            {Request::ResetFault, SystemState::Fault, SystemState::Fault, Command::Reset},
            {Request::ResetEStop, SystemState::EStop, SystemState::EStop, Command::ReleaseEStopAndReset},
        };
        for (SystemState from : kStates) {
            for (Request r : kRequests) {
                bool ok = false;
                SystemState to = from;
                Command c = Command::None;
                if (r == Request::EStop) {
                    ok = true;
                    to = SystemState::EStop;
                    c = Command::EStop;
                }
                for (const Allowed &a : allowed)
                    if (a.r == r && a.from == from) {
                        ok = true;
                        to = a.to;
                        c = a.c;
                    }
                QTest::addRow("%s / %s", describe(from), describe(r)) << from << r << ok << to << c;
            }
        }
    }

    void requestInEveryState()
    {
        QFETCH(SystemState, from);
        QFETCH(Request, request);
        QFETCH(bool, accepted);
        QFETCH(SystemState, to);
        QFETCH(Command, command);
        double t = 0;
        Supervisor s = driveTo(from, t);
        SupervisorInputs in = inputsFor(from);
        in.busy = false; // at rest, so that only the state decides
        const Decision d = s.request(request, in, t + 0.01);
        QCOMPARE(d.accepted, accepted);
        QCOMPARE(s.state(), to);
        QCOMPARE(d.command, accepted ? command : Command::None);
        if (!accepted)
            QVERIFY(std::string(d.reason).size() > 5);
        if (accepted && to != from) {
            QVERIFY(d.transition);
            QCOMPARE(d.transition->from, from);
            QCOMPARE(d.transition->to, to);
        }
    }

    // HZ-002: a clutch (dead-man) already held when teleoperation engages is stuck, latched or a
    // resting hand, and the robot would follow the input at once: engaging is refused until it
    // is released. The state's own reason comes first.
    void engageNeedsTheClutchReleased_data()
    {
        QTest::addColumn<SystemState>("from");
        QTest::addColumn<bool>("clutch");
        QTest::addColumn<bool>("accepted");
        QTest::addColumn<QString>("reason");
        QTest::newRow("Ready, clutch released") << SystemState::Ready << false << true << QString();
        QTest::newRow("Ready, clutch held") << SystemState::Ready << true << false << QStringLiteral("release the clutch first");
        QTest::newRow("Enabled, clutch held") << SystemState::Enabled << true << false << QStringLiteral("home the robot first");
        QTest::newRow("Connected, clutch held") << SystemState::Connected << true << false
                                                << QStringLiteral("teleoperation needs the Ready state");
    }
    void engageNeedsTheClutchReleased()
    {
        QFETCH(SystemState, from);
        QFETCH(bool, clutch);
        QFETCH(bool, accepted);
        QFETCH(QString, reason);
        double t = 0;
        Supervisor s = driveTo(from, t);
        SupervisorInputs in = inputsFor(from);
        in.clutchHeld = clutch;
        QCOMPARE(s.check(Request::EngageTeleop, in).accepted, accepted);
        const Decision d = s.request(Request::EngageTeleop, in, t + 0.01);
        QCOMPARE(d.accepted, accepted);
        if (accepted) {
            QCOMPARE(s.state(), SystemState::Teleoperation);
            QCOMPARE(d.command, Command::StartStreaming);
            return;
        }
        QCOMPARE(QString::fromLatin1(d.reason), reason);
        QCOMPARE(s.state(), from);
        QCOMPARE(d.command, Command::None);
        QVERIFY(!d.transition);
        // Released, the same request is accepted from Ready.
        if (from == SystemState::Ready) {
            in.clutchHeld = false;
            QVERIFY(s.request(Request::EngageTeleop, in, t + 0.02).accepted);
            QCOMPARE(s.state(), SystemState::Teleoperation);
        }
    }

    void faultsFromEveryPoweredState_data()
    {
        QTest::addColumn<SystemState>("from");
        QTest::addColumn<QString>("what");
        QTest::addColumn<SystemState>("to");
        QTest::addColumn<FaultReason>("reason");
        for (SystemState s : {SystemState::Enabled, SystemState::Homing, SystemState::Ready,
                              SystemState::Teleoperation, SystemState::Moving}) {
            QTest::addRow("%s plc link", describe(s)) << s << "plcLink" << SystemState::Fault << FaultReason::PlcLinkLost;
            QTest::addRow("%s pico link", describe(s)) << s << "picoLink" << SystemState::Fault << FaultReason::PicoLinkLost;
            QTest::addRow("%s plc fault", describe(s)) << s << "plcFault" << SystemState::Fault << FaultReason::PlcFault;
            QTest::addRow("%s pico fault", describe(s)) << s << "picoFault" << SystemState::Fault << FaultReason::PicoFault;
            QTest::addRow("%s following error", describe(s)) << s << "ferror" << SystemState::Fault << FaultReason::FollowingError;
            QTest::addRow("%s nan", describe(s)) << s << "nan" << SystemState::Fault << FaultReason::NonFiniteValue;
            QTest::addRow("%s plc estop", describe(s)) << s << "estop" << SystemState::EStop << FaultReason::EmergencyStop;
        }
        QTest::addRow("Connected plc link") << SystemState::Connected << "plcLink" << SystemState::Disconnected << FaultReason::None;
        QTest::addRow("Connected pico link") << SystemState::Connected << "picoLink" << SystemState::Disconnected << FaultReason::None;
        QTest::addRow("Connected nan") << SystemState::Connected << "nan" << SystemState::Fault << FaultReason::NonFiniteValue;
        QTest::addRow("Disconnected nan") << SystemState::Disconnected << "nan" << SystemState::Fault << FaultReason::NonFiniteValue;
        QTest::addRow("Fault plc estop") << SystemState::Fault << "estop" << SystemState::EStop << FaultReason::EmergencyStop;
    }

    void faultsFromEveryPoweredState()
    {
        QFETCH(SystemState, from);
        QFETCH(QString, what);
        QFETCH(SystemState, to);
        QFETCH(FaultReason, reason);
        double t = 0;
        Supervisor s = driveTo(from, t);
        SupervisorInputs in = inputsFor(from);
        in.picoRequired = true;
        if (what == QLatin1String("plcLink")) in.plcLinkUp = false;
        if (what == QLatin1String("picoLink")) in.picoLinkUp = false;
        if (what == QLatin1String("plcFault")) { in.plcFault = true; in.plcFaultCode = 6; }
        if (what == QLatin1String("picoFault")) in.picoFault = true;
        if (what == QLatin1String("ferror")) in.followingErrorExceeded = true;
        if (what == QLatin1String("nan")) in.nonFinite = true;
        if (what == QLatin1String("estop")) in.plcEStop = true;
        const Decision d = s.update(in, t + 0.01); // within one cycle
        QCOMPARE(s.state(), to);
        QCOMPARE(s.fault().reason, reason);
        QVERIFY(!s.motionAllowed());
        if (to == SystemState::Fault)
            QVERIFY(std::string(clearHint(reason)).size() > 5);
        if (to != from)
            QVERIFY(d.transition);
    }

    void faultResetNeedsTheCauseGone()
    {
        double t = 0;
        Supervisor s = driveTo(SystemState::Fault, t);
        SupervisorInputs in = inputsFor(SystemState::Fault);
        in.plcLinkUp = false;
        QVERIFY(!s.request(Request::ResetFault, in, t += 0.01).accepted);
        in.plcLinkUp = true;
        QCOMPARE(s.request(Request::ResetFault, in, t += 0.01).command, Command::Reset);
        s.update(in, t += 0.01); // PLC still reports the fault
        QCOMPARE(s.state(), SystemState::Fault);
        in.plcFault = false;
        in.drivesEnabled = false;
        s.update(in, t += 0.01);
        QCOMPARE(s.state(), SystemState::Connected);
        QCOMPARE(s.fault().reason, FaultReason::None);
        // RESET never re-powers: the drives need an explicit Enable again (drives that come on
        // without one are switched off: drivesOnWithoutAnEnableAreSwitchedOff).
        in.drivesEnabled = true;
        s.update(in, t += 0.01);
        QCOMPARE(s.state(), SystemState::Connected);
    }

    // HZ-041: the console's state and the drives agree after a fault. Connected means drives off:
    // a fault the console found leaves them on (holding), so its reset switches them off; drives
    // on in Connected without an Enable are switched off; "Drives off" is never refused while
    // they may be on; and a fault stays latched across a new supervisor (a new configuration).
    void drivesAgreeWithTheStateAfterAFault_data()
    {
        QTest::addColumn<bool>("consoleFault"); // true: following error (the PLC keeps the drives on)
        QTest::addColumn<bool>("drivesOnAtReset");
        QTest::addColumn<Command>("onClear");
        QTest::newRow("console fault, drives on: switched off") << true << true << Command::Disable;
        QTest::newRow("PLC fault, drives off: nothing to send") << false << false << Command::None;
        QTest::newRow("console fault, drives already off") << true << false << Command::None;
    }
    void drivesAgreeWithTheStateAfterAFault()
    {
        QFETCH(bool, consoleFault);
        QFETCH(bool, drivesOnAtReset);
        QFETCH(Command, onClear);
        double t = 0;
        Supervisor s = driveTo(SystemState::Ready, t);
        SupervisorInputs in = inputsFor(SystemState::Ready);
        if (consoleFault) {
            in.followingErrorExceeded = true;
            in.followingErrorAxes = 1;
        } else {
            in.plcFault = true;
            in.plcFaultCode = 2;
        }
        s.update(in, t += 0.01);
        QCOMPARE(s.state(), SystemState::Fault);
        in.followingErrorExceeded = false;
        in.plcFault = false;
        in.drivesEnabled = drivesOnAtReset;
        QCOMPARE(s.request(Request::ResetFault, in, t += 0.01).command, Command::Reset);
        const Decision cleared = s.update(in, t += 0.01);
        QCOMPARE(s.state(), SystemState::Connected);
        QCOMPARE(cleared.command, onClear);
        if (onClear == Command::Disable)
            QVERIFY(std::string(cleared.reason).find("drives off") != std::string::npos);
        // The PLC carries the Disable out: nothing more is sent, and Enable is needed again.
        in.drivesEnabled = false;
        for (int i = 0; i < 300; ++i)
            QCOMPARE(s.update(in, t += 0.01).command, Command::None);
        QCOMPARE(s.state(), SystemState::Connected);
    }

    void drivesOnWithoutAnEnableAreSwitchedOff_data()
    {
        QTest::addColumn<bool>("allOn");
        QTest::newRow("all drives on") << true;
        QTest::newRow("the PLC's on, the instrument's off (a restarted Pico)") << false;
    }
    void drivesOnWithoutAnEnableAreSwitchedOff()
    {
        // Connected (no Enable pending) and a drive reports on: a Disable after the confirmation
        // time, then once per confirmation time while they stay on; none once off.
        QFETCH(bool, allOn);
        double t = 0;
        Supervisor s = driveTo(SystemState::Connected, t);
        SupervisorInputs in = inputsFor(SystemState::Connected);
        in.drivesEnabled = allOn;
        in.anyDriveOn = true;
        std::vector<double> sent;
        const double t0 = t;
        for (int i = 0; i < 350; ++i) { // 3.5 s at 10 ms
            const Decision d = s.update(in, t += 0.01);
            if (d.command == Command::Disable)
                sent.push_back(t - t0);
            QCOMPARE(s.state(), SystemState::Connected);
        }
        QCOMPARE(sent.size(), std::size_t(3));
        QVERIFY2(sent[0] > Supervisor::kConfirmTimeoutS - 0.02 && sent[0] < Supervisor::kConfirmTimeoutS + 0.05, qPrintable(QString::number(sent[0])));
        QVERIFY(sent[1] - sent[0] > Supervisor::kConfirmTimeoutS);
        QVERIFY(sent[1] - sent[0] < Supervisor::kConfirmTimeoutS + 0.05);
        in.drivesEnabled = false;
        in.anyDriveOn = false;
        for (int i = 0; i < 300; ++i)
            QCOMPARE(s.update(in, t += 0.01).command, Command::None);
        // An Enable of this console is not undone: its drives on are the Enable's confirmation.
        QCOMPARE(s.request(Request::Enable, in, t += 0.01).command, Command::Enable);
        in.drivesEnabled = true;
        s.update(in, t += 0.01);
        QCOMPARE(s.state(), SystemState::Enabled);
        // "Drives off" in Connected while they are still on is accepted, not "not enabled".
        Supervisor c = driveTo(SystemState::Connected, t);
        SupervisorInputs on = inputsFor(SystemState::Connected);
        QVERIFY(!c.request(Request::Disable, on, t += 0.01).accepted); // off: nothing to switch off
        on.drivesEnabled = true;
        const Decision d = c.request(Request::Disable, on, t += 0.01);
        QVERIFY(d.accepted);
        QCOMPARE(d.command, Command::Disable);
    }

    void aCarriedFaultStaysLatched()
    {
        // A new supervisor (a new configuration applied in Fault) starts in the fault it carries:
        // links up and no cause left do not clear it; a reset does, as for any fault.
        Supervisor s;
        FaultInfo f;
        f.reason = FaultReason::PicoLinkLost;
        s.carryFault(f, 0.0);
        QCOMPARE(s.state(), SystemState::Fault);
        QCOMPARE(s.fault().reason, FaultReason::PicoLinkLost);
        SupervisorInputs in = nominal();
        double t = 0.0;
        for (int i = 0; i < 200; ++i)
            s.update(in, t += 0.01);
        QCOMPARE(s.state(), SystemState::Fault);
        QVERIFY(!s.request(Request::Enable, in, t += 0.01).accepted);
        QCOMPARE(s.request(Request::ResetFault, in, t += 0.01).command, Command::Reset);
        s.update(in, t += 0.01);
        QCOMPARE(s.state(), SystemState::Connected);
        QCOMPARE(s.fault().reason, FaultReason::None);
    }

    void estopIsLatched()
    {
        double t = 0;
        Supervisor s = driveTo(SystemState::Teleoperation, t);
        SupervisorInputs in = inputsFor(SystemState::Teleoperation);
        QCOMPARE(s.request(Request::EStop, in, t += 0.01).command, Command::EStop);
        in.plcEStop = true;
        in.estopSourceActive = true;
        for (int i = 0; i < 10; ++i)
            s.update(in, t += 0.01);
        QCOMPARE(s.state(), SystemState::EStop);
        QVERIFY(!s.request(Request::ResetEStop, in, t += 0.01).accepted); // cause still there
        QVERIFY(!s.request(Request::ResetFault, in, t += 0.01).accepted);
        QVERIFY(!s.request(Request::Enable, in, t += 0.01).accepted);
        in.estopSourceActive = false;
        QCOMPARE(s.request(Request::ResetEStop, in, t += 0.01).command, Command::ReleaseEStopAndReset);
        s.update(in, t += 0.01); // PLC has not cleared FAULT 5 yet
        QCOMPARE(s.state(), SystemState::EStop);
        in.plcEStop = false;
        in.drivesEnabled = false;
        in.streaming = false;
        s.update(in, t += 0.01);
        QCOMPARE(s.state(), SystemState::Connected);
    }

    void homingOutcomes()
    {
        double t = 0;
        Supervisor s = driveTo(SystemState::Homing, t);
        SupervisorInputs in = inputsFor(SystemState::Enabled);
        s.update(in, t += 0.5); // not started yet, within the confirmation time
        QCOMPARE(s.state(), SystemState::Homing);
        s.update(in, t += 0.6); // never started
        QCOMPARE(s.state(), SystemState::Fault);
        QCOMPARE(s.fault().reason, FaultReason::HomingFailed);

        t = 0;
        s = driveTo(SystemState::Homing, t);
        in.homing = true;
        s.update(in, t += 0.01);
        in.homing = false; // finished (one axis homed) but not all homed
        s.update(in, t += 0.01);
        QCOMPARE(s.state(), SystemState::Enabled);
    }

    // HZ-019: a homing the PLC confirmed that is still running at the time limit faults, with a
    // hold (STOP) and the axes still homing; one that ends in time does not. Fixed dt = 10 ms
    // from the request; the fault comes in the first cycle past the limit.
    void homingTimeLimit_data()
    {
        QTest::addColumn<double>("limitS");
        QTest::addColumn<double>("homingEndsS"); ///< when HOMING goes off (< 0: never)
        QTest::addColumn<double>("observeS");    ///< how long after the request the cycles run
        QTest::addColumn<int>("busyAxes");       ///< AXIS_BUSY while homing (b3 the wrist)
        QTest::addColumn<bool>("allHomedAtEnd");
        QTest::addColumn<SystemState>("expected");
        QTest::addColumn<int>("faultAxes");
        QTest::newRow("still homing one cycle before the limit") << 20.0 << -1.0 << 19.99 << 0x2 << true << SystemState::Homing << 0;
        QTest::newRow("still homing one cycle after the limit") << 20.0 << -1.0 << 20.01 << 0x2 << true << SystemState::Fault << 0x2;
        QTest::newRow("completes just before the limit") << 20.0 << 19.98 << 25.0 << 0x7 << true << SystemState::Ready << 0;
        QTest::newRow("per axis: q3 homed in time, not all homed") << 5.0 << 4.5 << 6.0 << 0x4 << false << SystemState::Enabled << 0;
        QTest::newRow("per axis: q1 and the wrist still homing") << 5.0 << -1.0 << 5.01 << (0x1 | 0x8) << true << SystemState::Fault << (0x1 | 0x8);
        QTest::newRow("default limit (240 s): at 239.99 s") << 0.0 << -1.0 << 239.99 << 0x7 << true << SystemState::Homing << 0;
        QTest::newRow("default limit (240 s): at 240.01 s") << 0.0 << -1.0 << 240.01 << 0x7 << true << SystemState::Fault << 0x7;
    }

    void homingTimeLimit()
    {
        QFETCH(double, limitS);
        QFETCH(double, homingEndsS);
        QFETCH(double, observeS);
        QFETCH(int, busyAxes);
        QFETCH(bool, allHomedAtEnd);
        QFETCH(SystemState, expected);
        QFETCH(int, faultAxes);
        SupervisorParams p;
        if (limitS > 0.0)
            p.homingTimeoutS = limitS;
        QCOMPARE(SupervisorParams{}.homingTimeoutS, 240.0);
        double t0 = 0;
        Supervisor s = driveTo(SystemState::Enabled, t0, p);
        SupervisorInputs in = inputsFor(SystemState::Enabled);
        QVERIFY(s.request(Request::Home, in, t0).accepted);
        QCOMPARE(s.state(), SystemState::Homing);
        constexpr double kDtS = 0.01;
        const long cycles = std::lround(observeS / kDtS);
        Decision faultDecision;
        double faultAt = -1.0;
        for (long k = 1; k <= cycles; ++k) {
            const double since = static_cast<double>(k) * kDtS;
            const bool homing = homingEndsS < 0.0 || since < homingEndsS;
            in.homing = homing;
            in.busy = homing;
            in.busyAxes = homing ? static_cast<std::uint8_t>(busyAxes) : 0;
            in.allHomed = !homing && allHomedAtEnd;
            const Decision d = s.update(in, t0 + since);
            if (d.transition && d.transition->to == SystemState::Fault && faultAt < 0.0) {
                faultDecision = d;
                faultAt = since;
            }
        }
        QCOMPARE(s.state(), expected);
        if (expected == SystemState::Fault) {
            QCOMPARE(s.fault().reason, FaultReason::HomingTimeout);
            QCOMPARE(int(s.fault().axes), faultAxes);
            QCOMPARE(s.fault().limitS, p.homingTimeoutS);
            QCOMPARE(faultDecision.command, Command::Hold); // STOP: the PLC cancels the HOME
            QVERIFY2(faultAt > p.homingTimeoutS && faultAt <= p.homingTimeoutS + kDtS + 1e-9, qPrintable(QString::number(faultAt)));
        } else {
            QCOMPARE(s.fault().reason, FaultReason::None);
        }
    }

    // A planned move still busy past planned × 1.1 + 1 s faults MoveTimeout with a hold; a move
    // that ends in time, or one whose plan is unknown (0), does not.
    void moveTimeLimit_data()
    {
        QTest::addColumn<double>("plannedS");
        QTest::addColumn<double>("busyUntilS"); ///< < 0: never ends
        QTest::addColumn<double>("observeS");
        QTest::addColumn<SystemState>("expected");
        // 2 s planned: limit 2 × 1.1 + 1 = 3.2 s
        QTest::newRow("busy one cycle before the limit") << 2.0 << -1.0 << 3.19 << SystemState::Moving;
        QTest::newRow("busy one cycle after the limit") << 2.0 << -1.0 << 3.21 << SystemState::Fault;
        QTest::newRow("ends late but within the limit") << 2.0 << 3.1 << 4.0 << SystemState::Ready;
        QTest::newRow("long move: 60 s planned, busy at 66.99 s") << 60.0 << -1.0 << 66.99 << SystemState::Moving;
        QTest::newRow("long move: 60 s planned, busy at 67.01 s") << 60.0 << -1.0 << 67.01 << SystemState::Fault;
        QTest::newRow("plan unknown: no limit") << 0.0 << -1.0 << 100.0 << SystemState::Moving;
    }

    void moveTimeLimit()
    {
        QFETCH(double, plannedS);
        QFETCH(double, busyUntilS);
        QFETCH(double, observeS);
        QFETCH(SystemState, expected);
        double t0 = 0;
        Supervisor s = driveTo(SystemState::Ready, t0);
        SupervisorInputs in = inputsFor(SystemState::Ready);
        in.plannedMoveS = plannedS;
        QVERIFY(s.request(Request::StartMove, in, t0).accepted);
        in.plannedMoveS = 0.0; // only the request carries it
        constexpr double kDtS = 0.01;
        const long cycles = std::lround(observeS / kDtS);
        Decision faultDecision;
        for (long k = 1; k <= cycles; ++k) {
            const double since = static_cast<double>(k) * kDtS;
            const bool busy = busyUntilS < 0.0 || since < busyUntilS;
            in.busy = busy;
            in.busyAxes = busy ? 0x2 : 0;
            in.inPosition = !busy;
            const Decision d = s.update(in, t0 + since);
            if (d.transition && d.transition->to == SystemState::Fault)
                faultDecision = d;
        }
        QCOMPARE(s.state(), expected);
        if (expected == SystemState::Fault) {
            QCOMPARE(s.fault().reason, FaultReason::MoveTimeout);
            QCOMPARE(int(s.fault().axes), 0x2);
            QCOMPARE(s.fault().limitS, plannedS * Supervisor::kMoveTimeFactor + Supervisor::kMoveTimeMarginS);
            QCOMPARE(faultDecision.command, Command::Hold);
        }
    }

    void moveAndStreamingOutcomes()
    {
        double t = 0;
        Supervisor s = driveTo(SystemState::Moving, t);
        SupervisorInputs in = inputsFor(SystemState::Moving);
        in.busy = false;
        in.inPosition = true;
        s.update(in, t += 0.01);
        QCOMPARE(s.state(), SystemState::Ready);

        t = 0;
        s = driveTo(SystemState::Teleoperation, t);
        in = inputsFor(SystemState::Teleoperation);
        in.streaming = false; // the PLC dropped STREAM (e.g. STOP)
        s.update(in, t += 0.01);
        QCOMPARE(s.state(), SystemState::Fault);
        QCOMPARE(s.fault().reason, FaultReason::StreamingLost);
    }

    void enableTimesOut()
    {
        double t = 0;
        Supervisor s = driveTo(SystemState::Connected, t);
        SupervisorInputs in = nominal();
        s.request(Request::Enable, in, t);
        s.update(in, t += 0.5);
        QCOMPARE(s.state(), SystemState::Connected);
        const Decision d = s.update(in, t += 0.6);
        QCOMPARE(s.state(), SystemState::Fault);
        QCOMPARE(d.command, Command::Disable);
        QCOMPARE(s.fault().reason, FaultReason::EnableTimeout);
    }

    void motionOnlyWhereAllowed()
    {
        for (SystemState st : kStates) {
            double t = 0;
            const Supervisor s = driveTo(st, t);
            const bool expected = st == SystemState::Homing || st == SystemState::Teleoperation || st == SystemState::Moving;
            QCOMPARE(s.motionAllowed(), expected);
            QCOMPARE(s.streamingAllowed(), st == SystemState::Teleoperation);
        }
    }
};

QTEST_APPLESS_MAIN(TestSupervisor)
#include "tst_supervisor.moc"
