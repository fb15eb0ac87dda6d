#include "replay_command.h"

#include "console_system.h"

#include "sc/drivers/recording_reader.h"
#include "sc/ui/review_window.h"

#include <QApplication>

namespace sc::app {

namespace {

const char *integrityWord(drivers::RecordingReader::Integrity i)
{
    switch (i) {
    case drivers::RecordingReader::Integrity::Ok: return "complete";
    case drivers::RecordingReader::Integrity::Truncated: return "truncated";
    case drivers::RecordingReader::Integrity::Mismatched: return "mismatched";
    }
    return "complete";
}

} // namespace

int runReplayHeadless(const ConsoleOptions &options, QTextStream &out, QTextStream &err)
{
    drivers::RecordingReader reader;
    QString error;
    if (!reader.open(options.replay, &error)) {
        err << "surgeon-console: " << error << Qt::endl;
        return 2;
    }
    const drivers::TelemetryTrack track = reader.scan();
    reader.adoptScan(track);
    reader.loadEvents({}, {dataDirectory()});
    if (options.summary) {
        out << QStringLiteral("recording: %1 in %2 (%3)").arg(reader.sessionName(), reader.directory(),
                                                              QLatin1String(integrityWord(reader.integrity())))
            << Qt::endl;
        out << reader.summary(track).text() << Qt::endl;
    }
    if (!options.exportCsv.isEmpty()) {
        const std::int64_t last = reader.frameCount() - 1;
        std::int64_t from = options.replayFromS ? reader.frameAtTime(*options.replayFromS) : 0;
        std::int64_t to = last;
        if (options.replayToS) {
            // The last frame at or before --to.
            to = reader.frameAtTime(*options.replayToS);
            if (to > last || reader.timeOf(to) > *options.replayToS + 1e-9)
                --to;
        }
        if (from > last || to < from) {
            err << QStringLiteral("surgeon-console: no frame between %1 s and %2 s (the recording is %3 s long)")
                       .arg(options.replayFromS.value_or(0.0)).arg(options.replayToS.value_or(reader.timeOf(last)))
                       .arg(reader.timeOf(last), 0, 'f', 3)
                << Qt::endl;
            return 2;
        }
        if (!reader.exportCsv(options.exportCsv, from, to, &error)) {
            err << "surgeon-console: " << error << Qt::endl;
            return 2;
        }
        out << QStringLiteral("wrote %1 rows (frames %2–%3) to %4").arg(to - from + 1).arg(from).arg(to).arg(options.exportCsv) << Qt::endl;
    }
    for (const QString &p : reader.problems())
        err << "surgeon-console: " << p << Qt::endl;
    if (reader.integrity() != drivers::RecordingReader::Integrity::Ok) {
        err << QStringLiteral("surgeon-console: the recording is %1 (see above); what is readable was used")
                   .arg(QLatin1String(integrityWord(reader.integrity())))
            << Qt::endl;
        return 2;
    }
    return 0;
}

int runReplayWindow(const ConsoleOptions &options, QTextStream &err)
{
    auto reader = std::make_unique<drivers::RecordingReader>();
    QString error;
    if (!reader->open(options.replay, &error)) {
        err << "surgeon-console: " << error << Qt::endl;
        return 2;
    }
    for (const QString &p : reader->problems())
        err << "surgeon-console: " << p << Qt::endl;
    ui::ReviewWindow window(std::move(reader), {dataDirectory()});
    window.resize(1600, 900);
    window.QWidget::show();
    return QApplication::exec();
}

} // namespace sc::app
