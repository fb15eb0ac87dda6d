#include "sc/drivers/recorder.h"

#include <QDebug>
#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QRegularExpression>
#include <QCoreApplication>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <mutex>
#include <system_error>

namespace sc::drivers {

namespace {

using Clock = std::chrono::steady_clock;

QString expandHome(const QString &path)
{
    if (path == QLatin1String("~"))
        return QDir::homePath();
    if (path.startsWith(QLatin1String("~/")))
        return QDir::homePath() + path.mid(1);
    return path;
}

QString megabytes(qint64 bytes)
{
    return QString::number(double(bytes) / 1e6, 'f', 1) + QStringLiteral(" MB");
}

void appendNumber(QByteArray &out, double v)
{
    if (!std::isfinite(v)) {
        out += "null";
        return;
    }
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    out += buf;
}

void appendString(QByteArray &out, const QString &s)
{
    out += '"';
    for (const char c : s.toUtf8()) {
        switch (c) {
        case '"': out += "\\\""; break;
        case '\\': out += "\\\\"; break;
        case '\n': out += "\\n"; break;
        case '\r': out += "\\r"; break;
        case '\t': out += "\\t"; break;
        default:
            if (static_cast<unsigned char>(c) < 0x20) {
                char buf[8];
                std::snprintf(buf, sizeof buf, "\\u%04x", c);
                out += buf;
            } else {
                out += c;
            }
        }
    }
    out += '"';
}

QString errnoText(int error)
{
    return QString::fromLocal8Bit(std::strerror(error));
}

/// Free bytes for an unprivileged writer on the file system holding \a dir (statvfs(2):
/// f_bavail × f_frsize), or -1 when unknown (statvfs failed, or a file system without a size:
/// ramfs, tmpfs size=0). Not QStorageInfo: that looks the path up in the mount table, which a
/// chroot or some containers lack (it then knows no size at all).
qint64 availableBytes(const QString &dir)
{
    struct statvfs fs {};
    if (::statvfs(QFile::encodeName(dir).constData(), &fs) != 0 || fs.f_blocks == 0)
        return -1;
    return qint64(fs.f_bavail) * qint64(fs.f_frsize);
}

/// "disk full" for the errors that mean it, else empty.
QString diskFullText(int error)
{
    if (error == ENOSPC)
        return QStringLiteral("disk full");
    if (error == EDQUOT)
        return QStringLiteral("disk quota exceeded");
    return {};
}

QString diskFullReason(const QString &what, const QString &dir)
{
    return QStringLiteral("recording stopped: %1 in %2 (the files recorded so far stay readable)").arg(what, dir);
}

struct WriteResult {
    int error = 0;         ///< 0, or the errno of the write(2) that failed
    qsizetype written = 0; ///< bytes written before it failed [B]
};

/// Writes all of \a data to \a fd (a short write is continued, as write(2) does when the disk
/// fills up within the data; the next one then fails with the reason).
WriteResult writeAll(int fd, const QByteArray &data)
{
    WriteResult r;
    while (r.written < data.size()) {
        const ssize_t n = ::write(fd, data.constData() + r.written, size_t(data.size() - r.written));
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0) {
            r.error = n < 0 ? errno : EIO;
            break;
        }
        r.written += n;
    }
    return r;
}

std::optional<int> parseFourcc(const QString &codec)
{
    const QByteArray c = codec.toLatin1();
    if (c.size() != 4 || codec.size() != 4)
        return std::nullopt;
    for (const char ch : c) {
        if (ch < 0x20 || ch > 0x7e)
            return std::nullopt;
    }
    return cv::VideoWriter::fourcc(c[0], c[1], c[2], c[3]);
}

} // namespace

struct Recorder::Shared {
    struct Item {
        CameraFramePtr frame;
        RecordingTelemetry telemetry;
    };

    mutable std::mutex mutex; // guards everything below
    std::condition_variable wake;
    std::deque<Item> queue;
    int capacity = 60;
    State state = State::Idle;
    bool stopRequested = false;
    bool selfStopped = false;
    CameraFramePtr last;
    RecordingTelemetry telemetry;
    Stats stats;
    QString error;
    StartRefusal startRefusal = StartRefusal::None;
    QString directory;
    QDateTime startTime;
    double fps = 30.0;
    cv::Size plannedSize{640, 480};
    double accumulatedS = 0.0;
    Clock::time_point activeSince;
    std::atomic<qint64> minFreeBytes{0};

    void push(const CameraFramePtr &frame)
    {
        if (!frame)
            return;
        {
            std::lock_guard lock(mutex);
            last = frame;
            if (state != State::Recording)
                return;
            if (int(queue.size()) >= capacity) {
                ++stats.framesDropped;
                return;
            }
            queue.push_back({frame, telemetry});
        }
        wake.notify_one();
    }

    double elapsedLocked() const
    {
        double s = accumulatedS;
        if (state == State::Recording)
            s += std::chrono::duration<double>(Clock::now() - activeSince).count();
        return s;
    }
};

Recorder::Recorder(RecordingSettings settings, QObject *parent)
    : QObject(parent), m_d(std::make_shared<Shared>()), m_settings(std::move(settings))
{
    qRegisterMetaType<sc::drivers::Recorder::State>();
    m_d->minFreeBytes = m_settings.minFreeBytes;
}

Recorder::~Recorder()
{
    stop();
    if (m_writer.joinable())
        m_writer.join();
}

void Recorder::attach(CameraSource *source)
{
    if (!source)
        return;
    {
        std::lock_guard lock(m_d->mutex);
        m_d->fps = source->settings().fps;
        m_d->plannedSize = cv::Size(source->settings().width, source->settings().height);
    }
    // The lambda holds the shared state, not `this`: a frame arriving while the recorder is
    // being destroyed still finds valid memory.
    std::shared_ptr<Shared> d = m_d;
    connect(source, &CameraSource::frameCaptured, this, [d](const CameraFramePtr &frame) { d->push(frame); },
            Qt::DirectConnection);
}

void Recorder::setFrameRate(double fps)
{
    if (fps > 0.0) {
        std::lock_guard lock(m_d->mutex);
        m_d->fps = fps;
    }
}

void Recorder::setQueueCapacity(int frames)
{
    std::lock_guard lock(m_d->mutex);
    if (m_d->state == State::Idle && frames > 0)
        m_d->capacity = frames;
}

void Recorder::setMinFreeBytes(qint64 bytes)
{
    m_d->minFreeBytes = bytes;
}

QString Recorder::baseName(const QDateTime &start, int part)
{
    return QStringLiteral("rec-%1-%2").arg(start.toString(QStringLiteral("yyyyMMdd-HHmmss"))).arg(part, 3, 10, QLatin1Char('0'));
}

Recorder::State Recorder::state() const
{
    std::lock_guard lock(m_d->mutex);
    return m_d->state;
}

QString Recorder::errorString() const
{
    std::lock_guard lock(m_d->mutex);
    return m_d->error;
}

Recorder::StartRefusal Recorder::startRefusal() const
{
    std::lock_guard lock(m_d->mutex);
    return m_d->startRefusal;
}

Recorder::Stats Recorder::stats() const
{
    std::lock_guard lock(m_d->mutex);
    Stats s = m_d->stats;
    s.elapsedS = m_d->elapsedLocked();
    s.queued = int(m_d->queue.size());
    return s;
}

QString Recorder::directory() const
{
    std::lock_guard lock(m_d->mutex);
    return m_d->directory;
}

void Recorder::setTelemetry(const RecordingTelemetry &telemetry)
{
    std::lock_guard lock(m_d->mutex);
    m_d->telemetry = telemetry;
}

void Recorder::pushFrame(const CameraFramePtr &frame)
{
    m_d->push(frame);
}

void Recorder::fail(const QString &message)
{
    {
        std::lock_guard lock(m_d->mutex);
        m_d->error = message;
    }
    qWarning().noquote() << "recorder:" << message;
    emit errorOccurred(message);
}

bool Recorder::refuse(StartRefusal why, const QString &message)
{
    {
        std::lock_guard lock(m_d->mutex);
        m_d->startRefusal = why;
    }
    fail(message);
    return false;
}

void Recorder::setState(State state)
{
    {
        std::lock_guard lock(m_d->mutex);
        if (m_d->state == state)
            return;
        if (m_d->state == State::Recording)
            m_d->accumulatedS = m_d->elapsedLocked();
        if (state == State::Recording)
            m_d->activeSince = Clock::now();
        m_d->state = state;
    }
    emit stateChanged(state);
}

bool Recorder::start(const QString &directory)
{
    if (state() != State::Idle)
        return refuse(StartRefusal::AlreadyRecording, QStringLiteral("already recording"));
    if (m_writer.joinable())
        m_writer.join(); // a writer that stopped itself (low disk, write error)

    // The settings first: they need no directory and create nothing.
    const QString dir = QDir::cleanPath(expandHome(directory.isEmpty() ? m_settings.directory : directory));
    if (dir.isEmpty() || dir == QLatin1String("."))
        return refuse(StartRefusal::Settings, QStringLiteral("no recording directory configured (recording.directory)"));
    const auto fourcc = parseFourcc(m_settings.codec);
    if (!fourcc) {
        return refuse(StartRefusal::Settings,
                      QStringLiteral("recording codec '%1' is not a FOURCC (four printable characters, e.g. MJPG)")
                          .arg(m_settings.codec));
    }
    static const QRegularExpression extension(QStringLiteral("^[A-Za-z0-9]{1,8}$"));
    if (!extension.match(m_settings.container).hasMatch()) {
        return refuse(StartRefusal::Settings,
                      QStringLiteral("recording container '%1' is not a file extension (e.g. mkv, avi)")
                          .arg(m_settings.container));
    }
    // OpenCV accepts MJPG for .mp4 and silently writes the stream under the tag 'mp4v' (a warning
    // on stderr only): refused, as MP4 is also the one container a crash leaves unreadable.
    if (m_settings.codec.compare(QLatin1String("MJPG"), Qt::CaseInsensitive) == 0 &&
        m_settings.container.compare(QLatin1String("mp4"), Qt::CaseInsensitive) == 0) {
        return refuse(StartRefusal::Settings,
                      QStringLiteral("cannot record codec '%1' into .%2 files: MP4 is not crash-safe (its index is written "
                                     "only when the file is closed, so a crash leaves no readable video) and has no MJPG "
                                     "tag (OpenCV would silently write 'mp4v'); record MJPG into .mkv")
                          .arg(m_settings.codec, m_settings.container));
    }

    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(QFile::encodeName(dir).toStdString()), ec);
    if (ec) {
        return refuse(StartRefusal::Directory, QStringLiteral("cannot create the recording directory %1: %2")
                                                   .arg(dir, QString::fromLocal8Bit(ec.message().c_str())));
    }
    // A file really created: access(W_OK) says yes to root on a directory it cannot write
    // (sysfs, procfs) and knows nothing of a file system that refuses new files.
    QByteArray writeProbe = QFile::encodeName(dir) + "/.probe-XXXXXX";
    const int probeFd = ::mkostemp(writeProbe.data(), O_CLOEXEC);
    if (probeFd < 0) {
        const int error = errno;
        if (const QString full = diskFullText(error); !full.isEmpty())
            return refuse(StartRefusal::DiskSpace, QStringLiteral("cannot record in %1: %2").arg(dir, full));
        return refuse(StartRefusal::Directory,
                      QStringLiteral("recording directory %1 is not writable: %2").arg(dir, errnoText(error)));
    }
    ::close(probeFd);
    ::unlink(writeProbe.constData());

    const qint64 minFree = m_d->minFreeBytes;
    const qint64 available = availableBytes(dir);
    if (available < 0) {
        qWarning().noquote() << "recorder: the free disk space in" << dir
                             << "is unknown (statvfs): the disk-space guard is off for this recording";
    } else if (available == 0) {
        return refuse(StartRefusal::DiskSpace, QStringLiteral("cannot record in %1: disk full").arg(dir));
    } else if (available < minFree) {
        return refuse(StartRefusal::DiskSpace, QStringLiteral("not enough free disk space to record in %1: %2 free, minimum %3")
                                                   .arg(dir, megabytes(available), megabytes(minFree)));
    }

    double fps;
    cv::Size size;
    {
        std::lock_guard lock(m_d->mutex);
        fps = m_d->fps;
        size = m_d->last ? m_d->last->image.size() : m_d->plannedSize;
    }
    // An unsupported FOURCC/container pair only prints to stderr: try a real writer first.
    const QString probe = dir + QStringLiteral("/.probe-%1.%2").arg(QCoreApplication::applicationPid()).arg(m_settings.container);
    bool opened = false;
    try {
        cv::VideoWriter w;
        opened = w.open(probe.toStdString(), cv::CAP_FFMPEG, *fourcc, fps, size, true) && w.isOpened();
        w.release();
    } catch (const cv::Exception &e) {
        qWarning().noquote() << "recorder: OpenCV:" << e.what();
    }
    QFile::remove(probe);
    if (!opened) {
        return refuse(StartRefusal::Settings,
                      QStringLiteral("cannot record codec '%1' into .%2 files: cv::VideoWriter did not open "
                                     "(supported pairs: MJPG/mkv, MJPG/avi, FFV1/mkv, XVID/avi, mp4v/mp4, avc1/mp4)")
                          .arg(m_settings.codec, m_settings.container));
    }

    QDateTime startTime = QDateTime::currentDateTime();
    auto taken = [&](const QDateTime &t) {
        return !QDir(dir).entryList({baseName(t, 1) + QStringLiteral(".*")}, QDir::Files).isEmpty();
    };
    while (taken(startTime))
        startTime = startTime.addSecs(1); // two recordings within one second: next free name

    {
        std::lock_guard lock(m_d->mutex);
        m_d->queue.clear();
        m_d->stopRequested = false;
        m_d->selfStopped = false;
        m_d->stats = Stats{};
        m_d->error.clear();
        m_d->startRefusal = StartRefusal::None;
        m_d->directory = dir;
        m_d->startTime = startTime;
        m_d->accumulatedS = 0.0;
    }
    setState(State::Recording);
    m_writer = std::thread([this] { writerLoop(); });
    return true;
}

void Recorder::pause()
{
    if (state() == State::Recording)
        setState(State::Paused);
}

void Recorder::resume()
{
    if (state() == State::Paused)
        setState(State::Recording);
}

void Recorder::stop()
{
    bool wasRecording = false;
    {
        std::lock_guard lock(m_d->mutex);
        m_d->stopRequested = true;
        wasRecording = m_d->state != State::Idle && !m_d->selfStopped;
    }
    m_d->wake.notify_all();
    if (!wasRecording) {
        if (m_writer.joinable())
            m_writer.join();
        return;
    }
    setState(State::Idle); // no new frames; the writer drains what is queued
    if (m_writer.joinable())
        m_writer.join();
    emit stopped(QString());
}

void Recorder::writerLoop()
{
    // The sidecar is written with write(2), not QFile: an unbuffered QFile reports a short write
    // (the disk filled up within the line) without an error ("Unknown error") and loses errno.
    struct Sidecar {
        int fd = -1;
        QString path;
        qint64 bytes = 0; // complete lines written
        Sidecar() = default;
        Sidecar(const Sidecar &) = delete;
        Sidecar &operator=(const Sidecar &) = delete;
        ~Sidecar() { close(); }
        void close()
        {
            if (fd >= 0)
                ::close(fd);
            fd = -1;
        }
    };
    struct Part {
        cv::VideoWriter writer;
        Sidecar sidecar;
        QString video;
        qint64 frames = 0;
        cv::Size size;
        Clock::time_point firstCapture;
    };
    RecordingSettings settings = m_settings;
    double fps;
    QString dir;
    QDateTime startTime;
    {
        std::lock_guard lock(m_d->mutex);
        fps = m_d->fps;
        dir = m_d->directory;
        startTime = m_d->startTime;
    }
    const int fourcc = *parseFourcc(settings.codec);
    // steady → Unix time, for the sidecar's wall-clock column.
    const auto unixOffset = std::chrono::duration_cast<std::chrono::nanoseconds>(
        std::chrono::system_clock::now().time_since_epoch() - Clock::now().time_since_epoch());

    std::unique_ptr<Part> part;
    int partNo = 0;
    QString stopReason;
    auto closePart = [&] {
        if (!part)
            return;
        part->writer.release(); // finalises the container (cues, index); on a full disk what was written stays readable
        part->sidecar.close();
        emit fileClosed(part->video, part->frames);
        part.reset();
    };
    auto openPart = [&](cv::Size size) -> bool {
        ++partNo;
        auto p = std::make_unique<Part>();
        const QString base = dir + QLatin1Char('/') + baseName(startTime, partNo);
        p->video = base + QLatin1Char('.') + settings.container;
        p->size = size;
        bool ok = false;
        try {
            ok = p->writer.open(p->video.toStdString(), cv::CAP_FFMPEG, fourcc, fps, size, true) && p->writer.isOpened();
        } catch (const cv::Exception &e) {
            qWarning().noquote() << "recorder: OpenCV:" << e.what();
        }
        if (!ok) {
            // OpenCV gives no errno: a full disk shows in the free space.
            stopReason = availableBytes(dir) == 0
                             ? diskFullReason(QStringLiteral("disk full"), dir)
                             : QStringLiteral("cannot open video file %1 (codec %2)").arg(p->video, settings.codec);
            return false;
        }
        p->sidecar.path = base + QStringLiteral(".jsonl");
        p->sidecar.fd =
            ::open(QFile::encodeName(p->sidecar.path).constData(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
        if (p->sidecar.fd < 0) {
            const int error = errno;
            const QString full = diskFullText(error);
            stopReason = !full.isEmpty() ? diskFullReason(full, dir)
                                         : QStringLiteral("cannot create sidecar %1: %2").arg(p->sidecar.path, errnoText(error));
            p->writer.release();
            return false;
        }
        part = std::move(p);
        {
            std::lock_guard lock(m_d->mutex);
            m_d->stats.part = partNo;
            m_d->stats.currentFile = part->video;
            m_d->stats.framesInFile = 0;
        }
        emit fileOpened(part->video);
        return true;
    };

    auto lastDiskCheck = Clock::now() - std::chrono::seconds(10);
    double sumWriteMs = 0.0;
    QByteArray line;
    line.reserve(512);
    for (;;) {
        Shared::Item item;
        bool have = false;
        {
            std::unique_lock lock(m_d->mutex);
            m_d->wake.wait_for(lock, std::chrono::milliseconds(200),
                               [&] { return !m_d->queue.empty() || m_d->stopRequested; });
            if (!m_d->queue.empty()) {
                item = std::move(m_d->queue.front());
                m_d->queue.pop_front();
                have = true;
            } else if (m_d->stopRequested) {
                break;
            }
        }
        if (Clock::now() - lastDiskCheck >= std::chrono::seconds(1)) {
            lastDiskCheck = Clock::now();
            const qint64 minFree = m_d->minFreeBytes;
            const qint64 available = availableBytes(dir);
            if (available == 0) {
                // Also with no minimum: OpenCV does not report a failed video write, the disk does.
                stopReason = diskFullReason(QStringLiteral("disk full"), dir);
                break;
            }
            if (available > 0 && available < minFree) {
                stopReason = QStringLiteral("recording stopped: only %1 free in %2 (minimum %3)")
                                 .arg(megabytes(available), dir, megabytes(minFree));
                break;
            }
        }
        if (!have)
            continue;
        const cv::Mat &image = item.frame->image;
        bool split = !part || image.size() != part->size; // FFmpeg silently drops a wrong size
        if (part && settings.splitSeconds > 0 && double(part->frames) >= settings.splitSeconds * fps)
            split = true;
        if (part && settings.splitBytes > 0 && QFileInfo(part->video).size() >= settings.splitBytes)
            split = true;
        if (split) {
            closePart();
            if (!openPart(image.size()))
                break;
            part->firstCapture = item.frame->captureTime;
        }
        const auto t0 = Clock::now();
        try {
            part->writer.write(image);
        } catch (const cv::Exception &e) {
            stopReason = QStringLiteral("writing %1 failed: %2").arg(part->video, QString::fromUtf8(e.what()));
            break;
        }
        // Sidecar line after the video frame: the sidecar never lists a frame not handed to the writer.
        const RecordingTelemetry &t = item.telemetry;
        const auto captureNs = std::chrono::duration_cast<std::chrono::nanoseconds>(
            item.frame->captureTime.time_since_epoch());
        line.clear();
        line += "{\"frame\":" + QByteArray::number(part->frames);
        line += ",\"source_frame\":" + QByteArray::number(qint64(item.frame->index));
        line += ",\"capture_ns\":" + QByteArray::number(qint64(captureNs.count()));
        line += ",\"unix_ms\":" + QByteArray::number(qint64((captureNs + unixOffset).count() / 1000000));
        line += ",\"t_s\":";
        appendNumber(line, std::chrono::duration<double>(item.frame->captureTime - part->firstCapture).count());
        line += ",\"state\":";
        appendString(line, t.state);
        line += ",\"q1_rad\":";
        appendNumber(line, t.q[0]);
        line += ",\"q2_m\":";
        appendNumber(line, t.q[1]);
        line += ",\"q3_m\":";
        appendNumber(line, t.q[2]);
        line += ",\"tip_m\":[";
        for (int i = 0; i < 3; ++i) {
            if (i)
                line += ',';
            appendNumber(line, t.tip[i]);
        }
        line += "],\"wrist\":{\"roll_rad\":";
        appendNumber(line, t.wrist[0]);
        line += ",\"pitch_rad\":";
        appendNumber(line, t.wrist[1]);
        line += ",\"yaw_rad\":";
        appendNumber(line, t.wrist[2]);
        line += ",\"grip\":";
        appendNumber(line, t.wrist[3]);
        line += "},\"qd\":[";
        for (int i = 0; i < 3; ++i) {
            if (i)
                line += ',';
            appendNumber(line, t.qd[i]);
        }
        line += "],\"insertion_m\":";
        appendNumber(line, t.insertion_m);
        line += t.clutch ? ",\"clutch\":true" : ",\"clutch\":false";
        line += ",\"scale\":";
        appendNumber(line, t.motionScale);
        line += ",\"fault\":";
        appendString(line, t.fault);
        line += "}\n";
        if (const WriteResult w = writeAll(part->sidecar.fd, line); w.error != 0) {
            // Drop the partial line: the sidecar ends with its last complete line.
            if (w.written > 0 && ::ftruncate(part->sidecar.fd, part->sidecar.bytes) != 0) {
                qWarning().noquote() << "recorder: cannot cut the partial last line of" << part->sidecar.path << ":"
                                     << errnoText(errno);
            }
            const QString full = diskFullText(w.error);
            stopReason = !full.isEmpty()
                             ? diskFullReason(full, dir)
                             : QStringLiteral("writing sidecar %1 failed: %2").arg(part->sidecar.path, errnoText(w.error));
            break;
        }
        part->sidecar.bytes += line.size();
        ++part->frames;
        const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        {
            std::lock_guard lock(m_d->mutex);
            ++m_d->stats.framesWritten;
            m_d->stats.framesInFile = part->frames;
            sumWriteMs += ms;
            m_d->stats.meanWriteMs = sumWriteMs / double(m_d->stats.framesWritten);
            m_d->stats.maxWriteMs = std::max(m_d->stats.maxWriteMs, ms);
        }
    }
    closePart();
    if (!stopReason.isEmpty()) {
        {
            std::lock_guard lock(m_d->mutex);
            m_d->selfStopped = true;
            m_d->queue.clear();
        }
        setState(State::Idle);
        fail(stopReason);
        emit stopped(stopReason);
    }
}

QString Recorder::snapshot(const QString &directory)
{
    CameraFramePtr frame;
    {
        std::lock_guard lock(m_d->mutex);
        frame = m_d->last;
    }
    if (!frame) {
        fail(QStringLiteral("no frame to snapshot yet"));
        return {};
    }
    const QString dir = QDir::cleanPath(expandHome(directory.isEmpty() ? m_settings.directory : directory));
    if (dir.isEmpty() || !QDir().mkpath(dir)) {
        fail(QStringLiteral("cannot create the snapshot directory '%1'").arg(dir));
        return {};
    }
    QString path = dir + QStringLiteral("/snap-%1.png").arg(QDateTime::currentDateTime().toString(QStringLiteral("yyyyMMdd-HHmmss-zzz")));
    for (int n = 2; QFileInfo::exists(path); ++n)
        path = dir + QStringLiteral("/snap-%1-%2.png").arg(QDateTime::currentDateTime().toString(QStringLiteral("yyyyMMdd-HHmmss-zzz"))).arg(n);
    bool ok = false;
    try {
        ok = cv::imwrite(path.toStdString(), frame->image, {cv::IMWRITE_PNG_COMPRESSION, 1});
    } catch (const cv::Exception &e) {
        qWarning().noquote() << "recorder: OpenCV:" << e.what();
    }
    if (!ok) {
        fail(QStringLiteral("cannot write snapshot %1").arg(path));
        return {};
    }
    return path;
}

} // namespace sc::drivers
