#pragma once
/// \file loop_rig.h
/// The robot as the control-loop tests drive it: a simulated PLC (a real Modbus TCP server) and,
/// when asked, a simulated Pico (a real TCP server), the console's clients connected to them, an
/// event log, a TestInput and the ControlLoop running on them. Stopped in the right order when
/// destroyed.

#include "test_input.h"

#include "sc/drivers/config.h"
#include "sc/drivers/control_loop.h"
#include "sc/drivers/event_log.h"
#include "sc/drivers/pico_client.h"
#include "sc/drivers/pico_simulator.h"
#include "sc/drivers/plc_client.h"
#include "sc/drivers/plc_simulator.h"

#include <functional>
#include <memory>

namespace sc::testing {

struct LoopRigOptions {
    bool instrument = false; ///< the instrument profile (the wrist on the Pico) instead of the endoscope
    bool pico = true;        ///< a Pico simulator and client (false: the loop runs without a wrist link)
    int loopHz = 100;        ///< teleop.loop_hz
    int plcHz = 250;         ///< plc.cycle_hz
    /// Changes to the defaults before anything starts (the endpoints are set afterwards).
    std::function<void(drivers::Config &)> configure;
};

class LoopRig {
public:
    /// Starts everything; null with \a error when a part did not start.
    static std::unique_ptr<LoopRig> start(const LoopRigOptions &options = {}, QString *error = nullptr);
    ~LoopRig();
    LoopRig(const LoopRig &) = delete;
    LoopRig &operator=(const LoopRig &) = delete;

    core::SystemState state() const { return loop->latest().state; }
    /// Waits (processing events) until the loop is in \a s; warns with the state it is in if not.
    bool waitState(core::SystemState s, int ms);
    /// Connected → drives on → homed: Ready.
    bool enableAndHome();

    drivers::Config config;
    std::unique_ptr<drivers::PlcSimulator> plcSim;
    std::unique_ptr<drivers::PicoSimulator> picoSim;
    std::unique_ptr<drivers::PlcClient> plc;
    std::unique_ptr<drivers::PicoClient> pico;
    drivers::EventLog log;
    TestInput input;
    std::unique_ptr<drivers::ControlLoop> loop;

private:
    LoopRig() = default;
};

} // namespace sc::testing
