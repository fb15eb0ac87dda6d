#include "loop_rig.h"

#include <QTest>

namespace sc::testing {

std::unique_ptr<LoopRig> LoopRig::start(const LoopRigOptions &options, QString *error)
{
    auto fail = [error](const QString &why) {
        if (error)
            *error = why;
        return std::unique_ptr<LoopRig>();
    };
    std::unique_ptr<LoopRig> rig(new LoopRig);
    drivers::Config &c = rig->config;
    c = drivers::ConfigStore::defaults();
    c.teleop.loopHz = options.loopHz;
    c.plc.cycleHz = options.plcHz;
    c.robot.activeTool = options.instrument ? core::ToolKind::Instrument : core::ToolKind::Endoscope;
    if (options.configure)
        options.configure(c);

    rig->plcSim = std::make_unique<drivers::PlcSimulator>();
    if (!rig->plcSim->start())
        return fail(QStringLiteral("the PLC simulator did not start"));
    c.plc.endpoint = {QStringLiteral("127.0.0.1"), rig->plcSim->port()};
    rig->plc = std::make_unique<drivers::PlcClient>(c.plc, c.robot);
    if (!rig->plc->configure().ok || !rig->plc->activate().ok)
        return fail(QStringLiteral("the PLC client did not start"));
    if (options.pico) {
        drivers::PicoSimulatorOptions po;
        po.token = c.pico.token;
        rig->picoSim = std::make_unique<drivers::PicoSimulator>(po);
        if (!rig->picoSim->start())
            return fail(QStringLiteral("the Pico simulator did not start"));
        c.pico.endpoint = {QStringLiteral("127.0.0.1"), rig->picoSim->port()};
        rig->pico = std::make_unique<drivers::PicoClient>(c.pico);
        if (!rig->pico->configure().ok || (options.instrument && !rig->pico->activate().ok))
            return fail(QStringLiteral("the Pico client did not start"));
    }
    rig->loop = std::make_unique<drivers::ControlLoop>(c, rig->plc.get(), rig->pico.get(), &rig->log);
    rig->loop->setInput(&rig->input);
    rig->input.set({}, 0);
    rig->loop->start();
    return rig;
}

LoopRig::~LoopRig()
{
    if (loop)
        loop->stop();
    if (plc)
        plc->stop();
    if (pico)
        pico->shutdown();
    if (picoSim)
        picoSim->stop();
    if (plcSim)
        plcSim->stop();
}

bool LoopRig::waitState(core::SystemState s, int ms)
{
    const bool ok = QTest::qWaitFor([&] { return state() == s; }, ms);
    if (!ok)
        qWarning("waiting for %s, still %s (%s)", core::describe(s), core::describe(state()), qPrintable(loop->latest().faultText));
    return ok;
}

bool LoopRig::enableAndHome()
{
    using S = core::SystemState;
    if (!waitState(S::Connected, 10000))
        return false;
    loop->request(core::Request::Enable);
    if (!waitState(S::Enabled, 5000))
        return false;
    loop->request(core::Request::Home);
    return waitState(S::Ready, 30000);
}

} // namespace sc::testing
