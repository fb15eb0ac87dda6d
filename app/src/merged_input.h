#pragma once
/// \file merged_input.h
/// One input for the control loop from several: the 3D mouse, keyboard jog (and its on-screen
/// pad) and a scripted input. Axes add up (clamped to ±1), buttons are OR-ed.

#include "sc/drivers/input.h"

#include <QList>
#include <QPointer>

namespace sc::app {

class MergedInput final : public drivers::InputSource {
    Q_OBJECT
public:
    using drivers::InputSource::InputSource;

    /// \a live: the source holds its value on purpose (keyboard, script), so its sample counts as
    /// fresh every cycle; otherwise (3D mouse) its own timestamp is kept for the stale check.
    void add(drivers::InputSource *source, bool live);

    drivers::InputSample latest() const override;
    QString name() const override;
    drivers::InputLinkState state() const override;

private:
    struct Entry {
        QPointer<drivers::InputSource> source;
        bool live;
    };
    QList<Entry> m_sources;
};

} // namespace sc::app
