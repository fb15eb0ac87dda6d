#include "sc/drivers/recording_reader.h"

#include <QDateTime>
#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QJsonArray>
#include <QJsonDocument>
#include <QProcess>
#include <QRegularExpression>
#include <QSaveFile>
#include <QStandardPaths>
#include <QTemporaryDir>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/avutil.h>
}

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>

namespace sc::drivers {

namespace {

/// rec-yyyyMMdd-HHmmss-NNN.ext → ("rec-yyyyMMdd-HHmmss", NNN)
const QRegularExpression &partPattern()
{
    static const QRegularExpression re(QStringLiteral(R"(^(rec-\d{8}-\d{6})-(\d{3,})\.(mkv|avi|mp4|mov)$)"));
    return re;
}

bool isVideoName(const QString &name)
{
    static const QRegularExpression re(QStringLiteral(R"(\.(mkv|avi|mp4|mov|webm)$)"), QRegularExpression::CaseInsensitiveOption);
    return re.match(name).hasMatch();
}

double number(const QJsonValue &v)
{
    return v.isDouble() ? v.toDouble() : kNoValue;
}

template <std::size_t N>
void numbers(const QJsonValue &v, std::array<double, N> &out)
{
    const QJsonArray a = v.toArray();
    for (std::size_t i = 0; i < N && i < std::size_t(a.size()); ++i)
        out[i] = number(a[qsizetype(i)]);
}

QString csvNumber(double v, int precision = 9)
{
    return std::isfinite(v) ? QString::number(v, 'g', precision) : QString();
}

QString csvText(const QString &s)
{
    if (!s.contains(QLatin1Char(',')) && !s.contains(QLatin1Char('"')) && !s.contains(QLatin1Char('\n')))
        return s;
    QString q = s;
    q.replace(QLatin1Char('"'), QStringLiteral("\"\""));
    return QLatin1Char('"') + q + QLatin1Char('"');
}

QString seconds(double s)
{
    return QString::number(s, 'f', 3) + QStringLiteral(" s");
}

/// Complete lines of \a path: the byte offset of every kIndexStride-th line and the end of the
/// last complete one (a line without its newline — cut by a kill — does not count).
std::int64_t indexLines(const QString &path, std::vector<std::int64_t> &offsets, QString *error)
{
    offsets.clear();
    QFile f(path);
    if (!f.open(QIODevice::ReadOnly)) {
        if (error)
            *error = QStringLiteral("cannot read the sidecar %1: %2").arg(path, f.errorString());
        return -1;
    }
    std::int64_t lines = 0, pos = 0, lineStart = 0;
    QByteArray buf(4 << 20, Qt::Uninitialized);
    offsets.push_back(0);
    for (;;) {
        const qint64 n = f.read(buf.data(), buf.size());
        if (n <= 0)
            break;
        const char *p = buf.constData();
        const char *end = p + n;
        while (p < end) {
            const void *nl = std::memchr(p, '\n', std::size_t(end - p));
            if (!nl)
                break;
            const char *q = static_cast<const char *>(nl);
            ++lines;
            lineStart = pos + (q - buf.constData()) + 1;
            if (lines % RecordingReader::kIndexStride == 0)
                offsets.push_back(lineStart);
            p = q + 1;
        }
        pos += n;
    }
    if (offsets.back() != lineStart)
        offsets.push_back(lineStart);
    return lines;
}

/// Lines of a sidecar in [offsets[block], next offset).
std::vector<QByteArray> readBlock(const QString &path, const std::vector<std::int64_t> &offsets, std::int64_t block)
{
    std::vector<QByteArray> lines;
    if (block < 0 || std::size_t(block + 1) >= offsets.size())
        return lines;
    QFile f(path);
    if (!f.open(QIODevice::ReadOnly) || !f.seek(offsets[std::size_t(block)]))
        return lines;
    const QByteArray data = f.read(offsets[std::size_t(block) + 1] - offsets[std::size_t(block)]);
    qsizetype start = 0;
    while (start < data.size()) {
        const qsizetype nl = data.indexOf('\n', start);
        if (nl < 0)
            break;
        lines.push_back(data.mid(start, nl - start));
        start = nl + 1;
    }
    return lines;
}

struct FormatCloser {
    AVFormatContext *ctx = nullptr;
    ~FormatCloser()
    {
        if (ctx)
            avformat_close_input(&ctx);
    }
};

bool endsWithJpegEoi(const AVPacket *pkt)
{
    // FFmpeg's MJPEG packets end with the EOI marker; a block cut by a kill does not.
    int n = pkt->size;
    while (n > 0 && pkt->data[n - 1] == 0)
        --n;
    return n >= 2 && pkt->data[n - 2] == 0xFF && pkt->data[n - 1] == 0xD9;
}

} // namespace

const char *toString(MarkerKind kind)
{
    switch (kind) {
    case MarkerKind::State: return "state";
    case MarkerKind::ClutchOn: return "clutch on";
    case MarkerKind::ClutchOff: return "clutch off";
    case MarkerKind::Fault: return "fault";
    case MarkerKind::EStop: return "E-stop";
    case MarkerKind::Split: return "split";
    case MarkerKind::Gap: return "gap";
    }
    return "state";
}

SidecarRecord parseSidecarLine(const QByteArray &line)
{
    SidecarRecord r;
    QJsonParseError err{};
    const QJsonDocument doc = QJsonDocument::fromJson(line, &err);
    if (err.error != QJsonParseError::NoError || !doc.isObject())
        return r;
    const QJsonObject o = doc.object();
    const QJsonValue frame = o.value(QLatin1String("frame"));
    const QJsonValue capture = o.value(QLatin1String("capture_ns"));
    if (!frame.isDouble() || !capture.isDouble())
        return r;
    r.valid = true;
    r.frame = frame.toInteger();
    r.sourceFrame = o.value(QLatin1String("source_frame")).toInteger(-1);
    r.captureNs = capture.toInteger();
    r.unixMs = o.value(QLatin1String("unix_ms")).toInteger();
    r.tS = number(o.value(QLatin1String("t_s")));
    r.state = o.value(QLatin1String("state")).toString();
    r.q = {number(o.value(QLatin1String("q1_rad"))), number(o.value(QLatin1String("q2_m"))), number(o.value(QLatin1String("q3_m")))};
    numbers(o.value(QLatin1String("qd")), r.qd);
    numbers(o.value(QLatin1String("tip_m")), r.tip);
    const QJsonObject w = o.value(QLatin1String("wrist")).toObject();
    r.wrist = {number(w.value(QLatin1String("roll_rad"))), number(w.value(QLatin1String("pitch_rad"))),
               number(w.value(QLatin1String("yaw_rad"))), number(w.value(QLatin1String("grip")))};
    r.insertionM = number(o.value(QLatin1String("insertion_m")));
    r.motionScale = number(o.value(QLatin1String("scale")));
    const QJsonValue clutch = o.value(QLatin1String("clutch"));
    r.clutch = clutch.isBool() ? int(clutch.toBool()) : -1;
    r.fault = o.value(QLatin1String("fault")).toString();
    return r;
}

std::optional<VideoProbe> probeVideo(const QString &path, QString *error)
{
    auto fail = [&](const QString &why) -> std::optional<VideoProbe> {
        if (error)
            *error = why;
        return std::nullopt;
    };
    av_log_set_level(AV_LOG_FATAL); // "File ended prematurely" of a killed recording is expected here
    FormatCloser f;
    const QByteArray name = QFile::encodeName(path);
    if (avformat_open_input(&f.ctx, name.constData(), nullptr, nullptr) < 0)
        return fail(QStringLiteral("%1 is not a video file FFmpeg can read").arg(path));
    if (avformat_find_stream_info(f.ctx, nullptr) < 0)
        return fail(QStringLiteral("%1: no stream information (not a recording?)").arg(path));
    const int si = av_find_best_stream(f.ctx, AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
    if (si < 0)
        return fail(QStringLiteral("%1 has no video stream").arg(path));
    AVStream *st = f.ctx->streams[si];
    VideoProbe v;
    const AVRational rate = st->avg_frame_rate.num > 0 ? st->avg_frame_rate : st->r_frame_rate;
    v.fps = rate.num > 0 && rate.den > 0 ? av_q2d(rate) : 0.0;
    v.width = st->codecpar->width;
    v.height = st->codecpar->height;
    v.codec = QString::fromLatin1(avcodec_get_name(st->codecpar->codec_id));
    if (const AVCodecDescriptor *d = avcodec_descriptor_get(st->codecpar->codec_id))
        v.intraOnly = (d->props & AV_CODEC_PROP_INTRA_ONLY) != 0;
    v.finalized = f.ctx->duration != AV_NOPTS_VALUE && f.ctx->duration_estimation_method != AVFMT_DURATION_FROM_BITRATE;
    if (v.fps <= 0.0 || v.width <= 0 || v.height <= 0)
        return fail(QStringLiteral("%1: the video has no frame rate or size").arg(path));

    // The last complete packet gives the number of readable frames. A closed file: found
    // through its index (a seek to 2 s before its end). A file without an index (the recorder
    // was killed) is read through once, packets only, nothing decoded (≈ 0.2 s per GB cached).
    bool seeked = false;
    if (v.finalized && f.ctx->duration > 2 * AV_TIME_BASE) {
        const std::int64_t ts = av_rescale_q(f.ctx->duration - 2 * AV_TIME_BASE, AV_TIME_BASE_Q, st->time_base)
                              + (st->start_time != AV_NOPTS_VALUE ? st->start_time : 0);
        seeked = av_seek_frame(f.ctx, si, ts, AVSEEK_FLAG_BACKWARD) >= 0;
    }
    if (!seeked)
        av_seek_frame(f.ctx, si, std::numeric_limits<std::int64_t>::min(), AVSEEK_FLAG_BACKWARD);
    const bool mjpeg = st->codecpar->codec_id == AV_CODEC_ID_MJPEG;
    std::int64_t last = AV_NOPTS_VALUE;
    AVPacket *pkt = av_packet_alloc();
    while (av_read_frame(f.ctx, pkt) >= 0) {
        if (pkt->stream_index == si && pkt->size > 0 && !(pkt->flags & AV_PKT_FLAG_CORRUPT) && (!mjpeg || endsWithJpegEoi(pkt))) {
            const std::int64_t t = pkt->pts != AV_NOPTS_VALUE ? pkt->pts : pkt->dts;
            if (t != AV_NOPTS_VALUE)
                last = std::max(last == AV_NOPTS_VALUE ? t : last, t);
        }
        av_packet_unref(pkt);
    }
    av_packet_free(&pkt);
    if (last == AV_NOPTS_VALUE)
        return fail(QStringLiteral("%1 holds no readable video frame").arg(path));
    const std::int64_t start = st->start_time != AV_NOPTS_VALUE ? st->start_time : 0;
    v.frames = std::llround(double(last - start) * av_q2d(st->time_base) * v.fps) + 1;
    return v;
}

/// The picture of one part at a time. MJPEG (the recorder's default) is demuxed with
/// libavformat and each packet decoded as the JPEG it is: that seeks by timestamp also in a file
/// without an index (a killed recording), where OpenCV's frame seek lands on the first frame.
/// Other codecs play through OpenCV.
struct RecordingReader::Video {
    int part = -1;
    std::int64_t next = 0; ///< local index of the frame the next read returns
    // MJPEG through libavformat
    AVFormatContext *ctx = nullptr;
    AVPacket *pkt = nullptr;
    int stream = -1;
    double timeBase = 0.0; ///< [s] per pts unit
    std::int64_t start = 0;
    double fps = 30.0;
    // everything else through OpenCV
    cv::VideoCapture capture;

    ~Video() { close(); }
    void close()
    {
        if (pkt)
            av_packet_free(&pkt);
        if (ctx)
            avformat_close_input(&ctx);
        capture.release();
        part = -1;
    }
    bool openDemux(const QString &path)
    {
        const QByteArray name = QFile::encodeName(path);
        if (avformat_open_input(&ctx, name.constData(), nullptr, nullptr) < 0)
            return false;
        if (avformat_find_stream_info(ctx, nullptr) < 0)
            return false;
        stream = av_find_best_stream(ctx, AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
        if (stream < 0)
            return false;
        AVStream *st = ctx->streams[stream];
        timeBase = av_q2d(st->time_base);
        start = st->start_time != AV_NOPTS_VALUE ? st->start_time : 0;
        pkt = av_packet_alloc();
        return pkt != nullptr;
    }
    /// The next packet of the video stream and its frame index, or -1 at the end.
    std::int64_t readPacket()
    {
        while (av_read_frame(ctx, pkt) >= 0) {
            const std::int64_t t = pkt->pts != AV_NOPTS_VALUE ? pkt->pts : pkt->dts;
            if (pkt->stream_index == stream && pkt->size > 0 && t != AV_NOPTS_VALUE)
                return std::llround(double(t - start) * timeBase * fps);
            av_packet_unref(pkt);
        }
        return -1;
    }
    cv::Mat demuxFrame(std::int64_t local)
    {
        if (local != next) {
            const std::int64_t pts = start + std::llround(double(local) / fps / timeBase);
            if (av_seek_frame(ctx, stream, pts, AVSEEK_FLAG_BACKWARD) < 0)
                return {};
        }
        for (;;) {
            const std::int64_t index = readPacket();
            if (index < 0)
                return {};
            if (index < local) {
                av_packet_unref(pkt);
                continue;
            }
            cv::Mat image;
            if (index == local)
                image = cv::imdecode(cv::Mat(1, pkt->size, CV_8U, pkt->data), cv::IMREAD_COLOR);
            av_packet_unref(pkt);
            next = index + 1;
            return image; // empty if the file has no such frame (index > local) or it is damaged
        }
    }
};

RecordingReader::RecordingReader() = default;
RecordingReader::~RecordingReader() = default;

bool RecordingReader::open(const QString &path, QString *error)
{
    auto fail = [&](const QString &why) {
        if (error)
            *error = why;
        m_parts.clear();
        return false;
    };
    m_parts.clear();
    m_problems.clear();
    m_events.clear();
    m_frameNs.clear();
    m_frames = 0;
    m_integrity = Integrity::Ok;
    m_openedPath = path;
    QStringList videos;
    const QFileInfo info(path);
    if (info.isDir()) {
        QDir dir(info.absoluteFilePath());
        std::map<QString, QStringList> sessions;
        for (const QString &name : dir.entryList(QDir::Files, QDir::Name)) {
            const auto m = partPattern().match(name);
            if (m.hasMatch())
                sessions[m.captured(1)] << dir.filePath(name);
        }
        if (sessions.empty())
            return fail(QStringLiteral("%1 is not a recording: no rec-*.mkv (with its .jsonl sidecar) in it").arg(path));
        if (sessions.size() > 1) {
            QStringList names;
            for (const auto &[n, files] : sessions)
                names << n;
            return fail(QStringLiteral("%1 holds %2 recordings (%3): give one of them as DIR/rec-yyyyMMdd-HHmmss or one video file")
                            .arg(path).arg(sessions.size()).arg(names.join(QStringLiteral(", "))));
        }
        m_session = sessions.begin()->first;
        videos = sessions.begin()->second;
        m_dir = dir.absolutePath();
    } else if (info.isFile()) {
        if (!isVideoName(info.fileName()))
            return fail(QStringLiteral("%1 is not a recording: expected a video file (.mkv, .avi, .mp4) or a recording directory").arg(path));
        videos << info.absoluteFilePath();
        const auto m = partPattern().match(info.fileName());
        m_session = m.hasMatch() ? m.captured(1) : info.completeBaseName();
        m_dir = info.absolutePath();
    } else {
        // DIR/rec-yyyyMMdd-HHmmss: the parts of one session.
        QDir dir(info.absolutePath());
        if (dir.exists()) {
            for (const QString &name : dir.entryList(QDir::Files, QDir::Name)) {
                const auto m = partPattern().match(name);
                if (m.hasMatch() && m.captured(1) == info.fileName())
                    videos << dir.filePath(name);
            }
        }
        if (videos.isEmpty())
            return fail(info.exists() ? QStringLiteral("%1 is not a recording").arg(path)
                                      : QStringLiteral("%1: no such recording (file or directory not found)").arg(path));
        m_session = info.fileName();
        m_dir = dir.absolutePath();
    }
    // Parts in their number's order (the names sort so, but not past 999).
    std::sort(videos.begin(), videos.end(), [](const QString &a, const QString &b) {
        const auto ma = partPattern().match(QFileInfo(a).fileName()), mb = partPattern().match(QFileInfo(b).fileName());
        if (ma.hasMatch() && mb.hasMatch())
            return ma.captured(2).toInt() < mb.captured(2).toInt();
        return a < b;
    });
    for (const QString &v : videos) {
        QString why;
        if (!addPart(v, &why))
            return fail(why);
    }
    checkIntegrity();
    return true;
}

bool RecordingReader::addPart(const QString &video, QString *error)
{
    const auto probe = probeVideo(video, error);
    if (!probe)
        return false;
    RecordingPart p;
    p.video = video;
    p.firstFrame = m_frames;
    p.frames = probe->frames;
    p.finalized = probe->finalized;
    p.fps = probe->fps;
    p.width = probe->width;
    p.height = probe->height;
    p.codec = probe->codec;
    p.videoBytes = QFileInfo(video).size();
    const QString sidecar = QFileInfo(video).absolutePath() + QLatin1Char('/') + QFileInfo(video).completeBaseName() + QStringLiteral(".jsonl");
    if (QFileInfo(sidecar).isFile()) {
        QString why;
        const std::int64_t lines = indexLines(sidecar, p.lineOffsets, &why);
        if (lines < 0) {
            m_problems << why;
        } else {
            p.sidecar = sidecar;
            p.sidecarLines = lines;
        }
    } else {
        m_problems << QStringLiteral("%1 has no sidecar (%2): its frames have no telemetry")
                          .arg(QFileInfo(video).fileName(), QFileInfo(sidecar).fileName());
    }
    m_frames += p.frames;
    m_parts.push_back(std::move(p));
    return true;
}

void RecordingReader::checkIntegrity()
{
    auto worst = [this](Integrity i) { m_integrity = std::max(m_integrity, i); };
    for (const RecordingPart &p : m_parts) {
        const QString name = QFileInfo(p.video).fileName();
        if (p.sidecar.isEmpty())
            worst(Integrity::Mismatched);
        if (!p.finalized) {
            worst(Integrity::Truncated);
            m_problems << QStringLiteral("%1 was not closed (the recorder was killed?): it plays up to its last good frame, %2 (%3 s)%4")
                              .arg(name).arg(p.frames).arg(double(p.frames) / p.fps, 0, 'f', 1)
                              .arg(p.sidecarLines > p.frames
                                       ? QStringLiteral("; the sidecar's last %1 lines describe frames lost with the writer's buffer").arg(p.sidecarLines - p.frames)
                                       : QString());
        } else if (!p.sidecar.isEmpty() && p.sidecarLines != p.frames) {
            worst(Integrity::Mismatched);
        }
        if (!p.sidecar.isEmpty() && p.sidecarLines < p.frames)
            m_problems << QStringLiteral("%1: the sidecar has %2 lines for %3 video frames: the last %4 frames have no telemetry")
                              .arg(name).arg(p.sidecarLines).arg(p.frames).arg(p.frames - p.sidecarLines);
        else if (p.finalized && !p.sidecar.isEmpty() && p.sidecarLines > p.frames)
            m_problems << QStringLiteral("%1: the sidecar has %2 lines for %3 video frames: the last %4 lines have no picture")
                              .arg(name).arg(p.sidecarLines).arg(p.frames).arg(p.sidecarLines - p.frames);
        if (!m_parts.empty() && p.fps != m_parts.front().fps)
            m_problems << QStringLiteral("%1 has another frame rate (%2 fps, the first part %3 fps)")
                              .arg(name).arg(p.fps).arg(m_parts.front().fps);
    }
}

int RecordingReader::partOf(std::int64_t frame) const
{
    if (frame < 0 || frame >= m_frames)
        return -1;
    auto it = std::upper_bound(m_parts.begin(), m_parts.end(), frame,
                               [](std::int64_t f, const RecordingPart &p) { return f < p.firstFrame; });
    return int(it - m_parts.begin()) - 1;
}

SidecarRecord RecordingReader::record(std::int64_t frame) const
{
    const int pi = partOf(frame);
    if (pi < 0)
        return {};
    const RecordingPart &p = m_parts[std::size_t(pi)];
    const std::int64_t local = frame - p.firstFrame;
    if (p.sidecar.isEmpty() || local >= p.sidecarLines)
        return {};
    const std::int64_t block = local / kIndexStride;
    std::lock_guard lock(m_cacheMutex);
    if (m_cachePart != pi || m_cacheBlock != block) {
        m_cacheLines = readBlock(p.sidecar, p.lineOffsets, block);
        m_cachePart = pi;
        m_cacheBlock = block;
    }
    const std::size_t i = std::size_t(local % kIndexStride);
    return i < m_cacheLines.size() ? parseSidecarLine(m_cacheLines[i]) : SidecarRecord{};
}

std::int64_t RecordingReader::frameAt(std::int64_t captureNs) const
{
    if (m_frames == 0)
        return 0;
    if (std::int64_t(m_frameNs.size()) == m_frames) {
        // Frames without a line have 0: they never match "at or before" wrongly as the times rise.
        auto it = std::upper_bound(m_frameNs.begin(), m_frameNs.end(), captureNs);
        return std::max<std::int64_t>(0, (it - m_frameNs.begin()) - 1);
    }
    std::int64_t lo = 0, hi = m_frames - 1;
    while (lo < hi) {
        const std::int64_t mid = (lo + hi + 1) / 2;
        const SidecarRecord r = record(mid);
        if (r.valid && r.captureNs > captureNs)
            hi = mid - 1;
        else
            lo = mid;
    }
    return lo;
}

TelemetryTrack RecordingReader::scan(const std::atomic<bool> *cancel) const
{
    TelemetryTrack t;
    const std::size_t n = std::size_t(m_frames);
    t.captureNs.assign(n, 0);
    t.sourceFrame.assign(n, -1);
    for (int k = 0; k < 3; ++k) {
        t.q[k].assign(n, NAN);
        t.qd[k].assign(n, NAN);
        t.tip[k].assign(n, NAN);
    }
    t.stateIndex.assign(n, 0);
    t.clutch.assign(n, -1);
    t.faultIndex.assign(n, 0);
    t.states << QString();
    for (const RecordingPart &p : m_parts) {
        if (p.sidecar.isEmpty())
            continue;
        QFile f(p.sidecar);
        if (!f.open(QIODevice::ReadOnly))
            continue;
        const std::int64_t end = p.lineOffsets.empty() ? 0 : p.lineOffsets.back();
        std::int64_t local = 0, read = 0;
        QByteArray carry;
        while (read < end && local < p.frames) {
            if (cancel && cancel->load())
                return t;
            QByteArray chunk = f.read(std::min<std::int64_t>(4 << 20, end - read));
            if (chunk.isEmpty())
                break;
            read += chunk.size();
            if (!carry.isEmpty())
                chunk.prepend(carry);
            qsizetype start = 0;
            for (;;) {
                const qsizetype nl = chunk.indexOf('\n', start);
                if (nl < 0 || local >= p.frames)
                    break;
                const SidecarRecord r = parseSidecarLine(chunk.mid(start, nl - start));
                const std::size_t i = std::size_t(p.firstFrame + local);
                if (!r.valid) {
                    if (t.corruptLines++ == 0)
                        t.firstCorruptFrame = std::int64_t(i);
                } else {
                    if (r.frame != local)
                        ++t.misnumbered;
                    t.captureNs[i] = r.captureNs;
                    t.sourceFrame[i] = r.sourceFrame;
                    for (int k = 0; k < 3; ++k) {
                        t.q[k][i] = float(r.q[std::size_t(k)]);
                        t.qd[k][i] = float(r.qd[std::size_t(k)]);
                        t.tip[k][i] = float(r.tip[std::size_t(k)]);
                    }
                    qsizetype s = t.states.indexOf(r.state);
                    if (s < 0 && t.states.size() < 255) {
                        t.states << r.state;
                        s = t.states.size() - 1;
                    }
                    t.stateIndex[i] = std::uint8_t(std::max<qsizetype>(0, s));
                    t.clutch[i] = std::int8_t(r.clutch);
                    if (!r.fault.isEmpty()) {
                        qsizetype fi = t.faults.indexOf(r.fault);
                        if (fi < 0 && t.faults.size() < 65535) {
                            t.faults << r.fault;
                            fi = t.faults.size() - 1;
                        }
                        t.faultIndex[i] = std::uint16_t(std::max<qsizetype>(0, fi));
                    }
                }
                ++local;
                start = nl + 1;
            }
            carry = chunk.mid(start);
        }
    }
    t.complete = true;
    return t;
}

void RecordingReader::adoptScan(const TelemetryTrack &track)
{
    if (!track.complete)
        return;
    m_frameNs = track.captureNs;
    // Frames without a line: the previous frame's time, so the times never fall.
    for (std::size_t i = 1; i < m_frameNs.size(); ++i)
        if (m_frameNs[i] == 0)
            m_frameNs[i] = m_frameNs[i - 1];
    if (track.corruptLines > 0) {
        m_integrity = std::max(m_integrity, Integrity::Mismatched);
        const QString text = QStringLiteral("%1 corrupt sidecar line%2 (first at frame %3): those frames have no telemetry")
                                 .arg(track.corruptLines).arg(track.corruptLines == 1 ? QString() : QStringLiteral("s")).arg(track.firstCorruptFrame);
        if (!m_problems.contains(text))
            m_problems << text;
    }
    if (track.misnumbered > 0) {
        m_integrity = std::max(m_integrity, Integrity::Mismatched);
        const QString text = QStringLiteral("%1 sidecar lines are not numbered as their frame (lines lost or added?)").arg(track.misnumbered);
        if (!m_problems.contains(text))
            m_problems << text;
    }
}

int RecordingReader::loadEvents(const QString &eventLog, const QStringList &searchDirs)
{
    m_events.clear();
    m_eventLogs.clear();
    if (m_frames == 0)
        return 0;
    // The recording's span, in both clocks, from its first and last lines.
    SidecarRecord first, last;
    for (std::int64_t f = 0; f < m_frames && !first.valid; ++f)
        first = record(f);
    for (std::int64_t f = m_frames - 1; f >= 0 && !last.valid; --f)
        last = record(f);
    if (!first.valid) {
        m_problems << QStringLiteral("no sidecar line: the event log cannot be placed on the video");
        return 0;
    }
    const std::int64_t sidecarOffsetNs = first.unixMs * 1'000'000 - first.captureNs; // unix − steady
    const std::int64_t frameNs = std::int64_t(1e9 / std::max(1.0, fps()));

    QStringList files;
    if (!eventLog.isEmpty()) {
        files << eventLog;
    } else {
        QStringList dirs{m_dir};
        dirs << searchDirs;
        for (const QString &d : dirs) {
            const QDir dir(d);
            for (const QFileInfo &fi : dir.entryInfoList({QStringLiteral("events-*.jsonl")}, QDir::Files, QDir::Name)) {
                // A log last written before the recording began has none of its events.
                if (fi.lastModified().toMSecsSinceEpoch() + 1000 < first.unixMs)
                    continue;
                if (!files.contains(fi.absoluteFilePath()))
                    files << fi.absoluteFilePath();
            }
        }
    }
    for (const QString &path : files) {
        QFile f(path);
        if (!f.open(QIODevice::ReadOnly)) {
            m_problems << QStringLiteral("cannot read the event log %1: %2").arg(path, f.errorString());
            continue;
        }
        int used = 0;
        while (!f.atEnd()) {
            const QByteArray line = f.readLine();
            const QJsonObject o = QJsonDocument::fromJson(line).object();
            if (o.isEmpty())
                continue;
            ReplayEvent e;
            e.monoNs = o.value(QLatin1String("mono_ns")).toInteger();
            e.wallMs = QDateTime::fromString(o.value(QLatin1String("wall")).toString(), Qt::ISODateWithMs).toMSecsSinceEpoch();
            // Same boot (the two clocks' offset agrees to 2 s): the steady clock, exact; else
            // the wall clock, moved onto the sidecar's steady clock.
            const std::int64_t eventOffsetNs = e.wallMs * 1'000'000 - e.monoNs;
            const std::int64_t ns = std::llabs(eventOffsetNs - sidecarOffsetNs) < 2'000'000'000LL
                                        ? e.monoNs
                                        : e.wallMs * 1'000'000 - sidecarOffsetNs;
            if (ns < first.captureNs || ns > last.captureNs + frameNs)
                continue;
            e.monoNs = ns;
            e.kind = o.value(QLatin1String("kind")).toString();
            e.source = o.value(QLatin1String("source")).toString();
            e.message = o.value(QLatin1String("message")).toString();
            e.data = o.value(QLatin1String("data")).toObject();
            e.frame = frameAt(ns);
            m_events.push_back(std::move(e));
            ++used;
        }
        if (used > 0 || !eventLog.isEmpty())
            m_eventLogs << path;
    }
    std::stable_sort(m_events.begin(), m_events.end(), [](const ReplayEvent &a, const ReplayEvent &b) { return a.monoNs < b.monoNs; });
    if (m_eventLogs.isEmpty())
        m_problems << QStringLiteral("no event log of the recording's time found (looked in %1): markers come from the sidecar only")
                          .arg((QStringList{m_dir} + searchDirs).join(QStringLiteral(", ")));
    return int(m_events.size());
}

std::vector<ReplayMarker> RecordingReader::markers(const TelemetryTrack &track) const
{
    std::vector<ReplayMarker> out;
    const std::size_t n = track.captureNs.size();
    const double fpsNow = std::max(1.0, fps());
    for (std::size_t k = 1; k < m_parts.size(); ++k)
        out.push_back({MarkerKind::Split, m_parts[k].firstFrame,
                       QStringLiteral("recording split: part %1, %2").arg(k + 1).arg(QFileInfo(m_parts[k].video).fileName()), 0});
    bool haveTransitions = false;
    bool haveFaults = false;
    for (const ReplayEvent &e : m_events) {
        const QString to = e.data.value(QLatin1String("to")).toString();
        if (e.source == QLatin1String("supervisor") && !to.isEmpty()) {
            haveTransitions = true;
            if (to == QLatin1String("E-Stop")) {
                out.push_back({MarkerKind::EStop, e.frame, e.message, 0});
                haveFaults = true;
            } else if (to == QLatin1String("Fault")) {
                out.push_back({MarkerKind::Fault, e.frame, e.message, 0});
                haveFaults = true;
            } else {
                out.push_back({MarkerKind::State, e.frame, e.message, 0});
            }
        } else if (e.kind == QLatin1String("fault")) {
            out.push_back({MarkerKind::Fault, e.frame, QStringLiteral("%1: %2").arg(e.source, e.message), 0});
            haveFaults = true;
        }
    }
    for (std::size_t i = 0; i < n; ++i) {
        const bool line = track.captureNs[i] != 0;
        if (!line)
            continue;
        std::size_t prev = i;
        while (prev > 0 && track.captureNs[prev - 1] == 0)
            --prev;
        const bool hasPrev = prev > 0;
        const std::size_t p = hasPrev ? prev - 1 : i;
        const QString &state = track.states[track.stateIndex[i]];
        const bool faulted = state == QLatin1String("E-STOP") || state == QLatin1String("FAULT");
        if (!haveTransitions && hasPrev && track.stateIndex[i] != track.stateIndex[p]) {
            QString text = QStringLiteral("%1 → %2").arg(track.states[track.stateIndex[p]], state);
            if (faulted && track.faultIndex[i] != 0)
                text += QStringLiteral(": ") + track.faults[track.faultIndex[i]];
            out.push_back({state == QLatin1String("E-STOP") ? MarkerKind::EStop : state == QLatin1String("FAULT") ? MarkerKind::Fault : MarkerKind::State,
                           std::int64_t(i), text, 0});
        }
        // A fault the state does not show (the state markers above have those).
        if (!haveFaults && !faulted && track.faultIndex[i] != 0 && (!hasPrev || track.faultIndex[p] != track.faultIndex[i]))
            out.push_back({MarkerKind::Fault, std::int64_t(i), track.faults[track.faultIndex[i]], 0});
        if (hasPrev && track.clutch[i] >= 0 && track.clutch[p] >= 0 && track.clutch[i] != track.clutch[p])
            out.push_back({track.clutch[i] ? MarkerKind::ClutchOn : MarkerKind::ClutchOff, std::int64_t(i),
                           track.clutch[i] ? QStringLiteral("clutch on") : QStringLiteral("clutch off"), 0});
        // A gap: camera frames the recording does not have (queue full, paused).
        const int part = partOf(std::int64_t(i));
        if (hasPrev && partOf(std::int64_t(p)) == part && track.sourceFrame[i] >= 0 && track.sourceFrame[p] >= 0) {
            const std::int64_t missing = track.sourceFrame[i] - track.sourceFrame[p] - 1;
            const double dtS = double(track.captureNs[i] - track.captureNs[p]) / 1e9;
            if (missing > 0)
                out.push_back({MarkerKind::Gap, std::int64_t(i),
                               QStringLiteral("%1 camera frame%2 not recorded before this one (queue full or paused; %3 s)")
                                   .arg(missing).arg(missing == 1 ? QString() : QStringLiteral("s")).arg(dtS, 0, 'f', 3),
                               missing});
            else if (dtS > 2.5 / fpsNow)
                out.push_back({MarkerKind::Gap, std::int64_t(i),
                               QStringLiteral("no camera frame for %1 s before this one (the camera stalled)").arg(dtS, 0, 'f', 3), 0});
        }
        if (i - prev > 0)
            out.push_back({MarkerKind::Gap, std::int64_t(prev), QStringLiteral("%1 frames without a sidecar line").arg(i - prev), std::int64_t(i - prev)});
    }
    std::stable_sort(out.begin(), out.end(), [](const ReplayMarker &a, const ReplayMarker &b) { return a.frame < b.frame; });
    return out;
}

double RecordingReader::timeOf(std::int64_t frame) const
{
    if (std::int64_t(m_frameNs.size()) == m_frames && m_frames > 0) {
        frame = std::clamp<std::int64_t>(frame, 0, m_frames - 1);
        return double(m_frameNs[std::size_t(frame)] - m_frameNs.front()) / 1e9;
    }
    const SidecarRecord a = record(0), b = record(frame);
    if (a.valid && b.valid)
        return double(b.captureNs - a.captureNs) / 1e9;
    return double(frame) / std::max(1.0, fps());
}

std::int64_t RecordingReader::frameAtTime(double s) const
{
    if (m_frames == 0)
        return 0;
    const SidecarRecord a = record(0);
    const std::int64_t first = std::int64_t(m_frameNs.empty() ? (a.valid ? a.captureNs : 0) : m_frameNs.front());
    if (m_frameNs.empty() && !a.valid)
        return std::clamp<std::int64_t>(std::int64_t(std::ceil(s * fps() - 1e-9)), 0, m_frames);
    const std::int64_t ns = first + std::int64_t(std::llround(s * 1e9));
    // First frame at or after: the frame at or before, plus one unless exact.
    std::int64_t f = frameAt(ns);
    const double t = timeOf(f);
    if (t + 1e-9 < s)
        ++f;
    return std::clamp<std::int64_t>(f, 0, m_frames);
}

ReplaySummary RecordingReader::summary(const TelemetryTrack &track) const
{
    ReplaySummary s;
    s.frames = m_frames;
    s.parts = int(m_parts.size());
    s.fps = fps();
    const std::size_t n = track.captureNs.size();
    std::int64_t firstNs = 0, lastNs = 0;
    std::vector<double> inState(std::size_t(track.states.size()), 0.0);
    std::size_t prev = n;
    for (std::size_t i = 0; i < n; ++i) {
        if (track.captureNs[i] == 0)
            continue;
        if (firstNs == 0)
            firstNs = track.captureNs[i];
        lastNs = track.captureNs[i];
        if (prev < n) {
            inState[track.stateIndex[prev]] += double(track.captureNs[i] - track.captureNs[prev]) / 1e9;
            const double d = std::hypot(double(track.tip[0][i] - track.tip[0][prev]), double(track.tip[1][i] - track.tip[1][prev]),
                                        double(track.tip[2][i] - track.tip[2][prev]));
            if (std::isfinite(d))
                s.tipPathM += d;
        }
        prev = i;
    }
    s.durationS = double(lastNs - firstNs) / 1e9;
    // The speed over ≥ 100 ms: the sidecar repeats a snapshot until the next one arrives, so a
    // frame-to-frame speed would alternate between 0 and twice the real one.
    std::size_t j = 0;
    for (std::size_t i = 0; i < n; ++i) {
        if (track.captureNs[i] == 0 || !std::isfinite(track.tip[0][i]))
            continue;
        j = std::max(j, i + 1);
        while (j < n && (track.captureNs[j] == 0 || track.captureNs[j] - track.captureNs[i] < 100'000'000))
            ++j;
        if (j >= n)
            break;
        const double dt = double(track.captureNs[j] - track.captureNs[i]) / 1e9;
        const double d = std::hypot(double(track.tip[0][j] - track.tip[0][i]), double(track.tip[1][j] - track.tip[1][i]),
                                    double(track.tip[2][j] - track.tip[2][i]));
        if (std::isfinite(d) && dt > 0 && dt < 1.0)
            s.maxTipSpeedMS = std::max(s.maxTipSpeedMS, d / dt);
    }
    for (qsizetype k = 0; k < track.states.size(); ++k)
        if (inState[std::size_t(k)] > 0.0 || (!track.states[k].isEmpty()))
            s.timeInState.emplace_back(track.states[k].isEmpty() ? QStringLiteral("(no line)") : track.states[k], inState[std::size_t(k)]);
    for (const ReplayMarker &m : markers(track)) {
        if (m.kind == MarkerKind::Gap)
            s.gaps.push_back(m);
    }
    for (const ReplayEvent &e : m_events) {
        if (e.kind == QLatin1String("fault") || e.data.value(QLatin1String("to")).toString() == QLatin1String("E-Stop")) {
            ReplayEvent f = e;
            f.monoNs -= firstNs; // as "since the first frame"
            s.faults.push_back(f);
        }
    }
    if (m_events.empty()) {
        for (const ReplayMarker &m : markers(track)) {
            if (m.kind == MarkerKind::Fault || m.kind == MarkerKind::EStop) {
                ReplayEvent f;
                f.frame = m.frame;
                f.monoNs = track.captureNs[std::size_t(m.frame)] - firstNs;
                f.kind = QStringLiteral("fault");
                f.message = m.text;
                s.faults.push_back(f);
            }
        }
    }
    return s;
}

QString ReplaySummary::text() const
{
    QStringList l;
    l << QStringLiteral("duration: %1 (%2 frames, %3 fps, %4 part%5)")
             .arg(seconds(durationS)).arg(frames).arg(fps, 0, 'f', 2).arg(parts).arg(parts == 1 ? QString() : QStringLiteral("s"));
    l << QStringLiteral("gaps: %1").arg(gaps.size());
    for (const ReplayMarker &g : gaps)
        l << QStringLiteral("  frame %1: %2").arg(g.frame).arg(g.text);
    l << QStringLiteral("time in each state:");
    for (const auto &[state, t] : timeInState)
        l << QStringLiteral("  %1: %2").arg(state, seconds(t));
    l << QStringLiteral("faults: %1").arg(faults.size());
    for (const ReplayEvent &f : faults)
        l << QStringLiteral("  %1 (frame %2): %3").arg(seconds(double(f.monoNs) / 1e9)).arg(f.frame).arg(f.message);
    l << QStringLiteral("tip path length: %1 mm").arg(tipPathM * 1e3, 0, 'f', 1);
    l << QStringLiteral("max tip speed: %1 mm/s").arg(maxTipSpeedMS * 1e3, 0, 'f', 1);
    return l.join(QLatin1Char('\n'));
}

cv::Mat RecordingReader::frame(std::int64_t frame)
{
    const int pi = partOf(frame);
    if (pi < 0)
        return {};
    if (!m_video)
        m_video = std::make_unique<Video>();
    Video &v = *m_video;
    const RecordingPart &p = m_parts[std::size_t(pi)];
    const std::int64_t local = frame - p.firstFrame;
    const bool mjpeg = p.codec == QLatin1String("mjpeg");
    if (v.part != pi) {
        v.close();
        v.fps = p.fps;
        if (mjpeg ? !v.openDemux(p.video) : !v.capture.open(p.video.toStdString(), cv::CAP_FFMPEG)) {
            v.close();
            return {};
        }
        v.part = pi;
        v.next = 0;
    }
    if (mjpeg) {
        cv::Mat image = v.demuxFrame(local);
        if (image.empty())
            v.close(); // reopen next time
        return image;
    }
    if (local != v.next) {
        if (local > v.next && local - v.next <= 4) {
            while (v.next < local && v.capture.grab())
                ++v.next;
        } else {
            v.capture.set(cv::CAP_PROP_POS_FRAMES, double(local));
            v.next = local;
        }
    }
    cv::Mat image;
    if (!v.capture.read(image) || image.empty()) {
        v.close();
        return {};
    }
    ++v.next;
    return image;
}

bool RecordingReader::exportCsv(const QString &path, std::int64_t from, std::int64_t to, QString *error) const
{
    from = std::clamp<std::int64_t>(from, 0, std::max<std::int64_t>(0, m_frames - 1));
    to = std::clamp<std::int64_t>(to, from, std::max<std::int64_t>(0, m_frames - 1));
    QSaveFile out(path);
    if (!out.open(QIODevice::WriteOnly | QIODevice::Text)) {
        if (error)
            *error = QStringLiteral("cannot write %1: %2").arg(path, out.errorString());
        return false;
    }
    out.write("frame,part,part_frame,t_s,capture_ns,unix_ms,source_frame,state,q1_rad,q2_m,q3_m,q1d_rad_s,q2d_m_s,q3d_m_s,"
              "tip_x_m,tip_y_m,tip_z_m,insertion_m,clutch,motion_scale,roll_rad,pitch_rad,yaw_rad,grip,fault\n");
    const SidecarRecord first = record(0);
    for (std::int64_t f = from; f <= to && m_frames > 0; ++f) {
        const int pi = partOf(f);
        const SidecarRecord r = record(f);
        QStringList c;
        c << QString::number(f) << QString::number(pi + 1) << QString::number(f - m_parts[std::size_t(pi)].firstFrame);
        if (r.valid) {
            c << QString::number(first.valid ? double(r.captureNs - first.captureNs) / 1e9 : r.tS, 'f', 6)
              << QString::number(r.captureNs) << QString::number(r.unixMs) << QString::number(r.sourceFrame) << csvText(r.state);
            for (double v : r.q)
                c << csvNumber(v);
            for (double v : r.qd)
                c << csvNumber(v);
            for (double v : r.tip)
                c << csvNumber(v);
            c << csvNumber(r.insertionM) << (r.clutch < 0 ? QString() : QString::number(r.clutch)) << csvNumber(r.motionScale);
            for (double v : r.wrist)
                c << csvNumber(v);
            c << csvText(r.fault);
        } else {
            for (int k = 0; k < 22; ++k)
                c << QString();
        }
        out.write(c.join(QLatin1Char(',')).toUtf8() + '\n');
    }
    if (!out.commit()) {
        if (error)
            *error = QStringLiteral("cannot write %1: %2").arg(path, out.errorString());
        return false;
    }
    return true;
}

bool RecordingReader::exportClip(const QString &videoPath, std::int64_t from, std::int64_t to, QString *error, bool *reencoded)
{
    auto fail = [&](const QString &why) {
        if (error)
            *error = why;
        return false;
    };
    if (m_frames == 0)
        return fail(QStringLiteral("the recording has no frames"));
    from = std::clamp<std::int64_t>(from, 0, m_frames - 1);
    to = std::clamp<std::int64_t>(to, from, m_frames - 1);
    const QFileInfo outInfo(videoPath);
    const QString sidecarPath = outInfo.absolutePath() + QLatin1Char('/') + outInfo.completeBaseName() + QStringLiteral(".jsonl");
    for (const RecordingPart &p : m_parts)
        if (QFileInfo(p.video) == outInfo || QFileInfo(p.sidecar) == QFileInfo(sidecarPath))
            return fail(QStringLiteral("%1 is part of the recording: export to another file").arg(videoPath));
    QTemporaryDir tmp(outInfo.absolutePath() + QStringLiteral("/.export-XXXXXX"));
    if (!tmp.isValid())
        return fail(QStringLiteral("cannot write in %1: %2").arg(outInfo.absolutePath(), tmp.errorString()));

    const QString ffmpeg = QStandardPaths::findExecutable(QStringLiteral("ffmpeg"));
    bool intra = !ffmpeg.isEmpty();
    for (int pi = partOf(from); pi <= partOf(to); ++pi) {
        const auto probe = probeVideo(m_parts[std::size_t(pi)].video);
        intra = intra && probe && probe->intraOnly;
    }
    if (reencoded)
        *reencoded = !intra;
    const QString tmpVideo = tmp.filePath(QStringLiteral("clip.mkv"));
    if (intra) {
        // Re-mux: each part's stretch copied packet by packet (every frame is a key frame, so the
        // cut is exact), then the stretches joined by the concat demuxer.
        QStringList segments;
        for (int pi = partOf(from); pi <= partOf(to); ++pi) {
            const RecordingPart &p = m_parts[std::size_t(pi)];
            const std::int64_t a = std::max(from, p.firstFrame) - p.firstFrame;
            const std::int64_t b = std::min(to, p.firstFrame + p.frames - 1) - p.firstFrame;
            const QString seg = tmp.filePath(QStringLiteral("seg-%1.mkv").arg(pi));
            QProcess ff;
            ff.start(ffmpeg, {QStringLiteral("-nostdin"), QStringLiteral("-v"), QStringLiteral("error"), QStringLiteral("-y"),
                              QStringLiteral("-ss"), QString::number((double(a) + 0.25) / p.fps, 'f', 6), QStringLiteral("-i"), p.video,
                              QStringLiteral("-map"), QStringLiteral("0:v:0"), QStringLiteral("-frames:v"), QString::number(b - a + 1),
                              QStringLiteral("-c"), QStringLiteral("copy"), seg});
            if (!ff.waitForFinished(600000) || ff.exitStatus() != QProcess::NormalExit || ff.exitCode() != 0)
                return fail(QStringLiteral("ffmpeg could not cut %1: %2").arg(p.video, QString::fromLocal8Bit(ff.readAllStandardError()).trimmed()));
            segments << seg;
        }
        if (segments.size() == 1) {
            QFile::rename(segments.front(), tmpVideo);
        } else {
            QFile list(tmp.filePath(QStringLiteral("list.txt")));
            if (!list.open(QIODevice::WriteOnly))
                return fail(QStringLiteral("cannot write %1").arg(list.fileName()));
            for (const QString &s : segments)
                list.write("file '" + QFile::encodeName(s) + "'\n");
            list.close();
            QProcess ff;
            ff.start(ffmpeg, {QStringLiteral("-nostdin"), QStringLiteral("-v"), QStringLiteral("error"), QStringLiteral("-y"),
                              QStringLiteral("-f"), QStringLiteral("concat"), QStringLiteral("-safe"), QStringLiteral("0"),
                              QStringLiteral("-i"), list.fileName(), QStringLiteral("-c"), QStringLiteral("copy"), tmpVideo});
            if (!ff.waitForFinished(600000) || ff.exitStatus() != QProcess::NormalExit || ff.exitCode() != 0)
                return fail(QStringLiteral("ffmpeg could not join the parts: %1").arg(QString::fromLocal8Bit(ff.readAllStandardError()).trimmed()));
        }
    } else {
        // Not intra-only (or no ffmpeg): decoded and re-encoded to MJPG, frame by frame.
        cv::VideoWriter w;
        const RecordingPart &p = m_parts[std::size_t(partOf(from))];
        if (!w.open(tmpVideo.toStdString(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), p.fps,
                    cv::Size(p.width, p.height), true) || !w.isOpened())
            return fail(QStringLiteral("cannot write %1 with OpenCV").arg(tmpVideo));
        for (std::int64_t f = from; f <= to; ++f) {
            cv::Mat image = frame(f);
            if (image.empty())
                return fail(QStringLiteral("frame %1 cannot be read").arg(f));
            if (image.cols != p.width || image.rows != p.height)
                return fail(QStringLiteral("frame %1 has another size: export a range of one size").arg(f));
            w.write(image);
        }
        w.release();
    }
    // The sidecar of the clip: the lines of the range, numbered from 0, t_s from its first frame.
    QFile side(tmp.filePath(QStringLiteral("clip.jsonl")));
    if (!side.open(QIODevice::WriteOnly))
        return fail(QStringLiteral("cannot write %1").arg(side.fileName()));
    std::int64_t firstNs = -1;
    for (std::int64_t f = from; f <= to; ++f) {
        const int pi = partOf(f);
        const RecordingPart &p = m_parts[std::size_t(pi)];
        const std::int64_t local = f - p.firstFrame;
        std::vector<QByteArray> block = readBlock(p.sidecar, p.lineOffsets, local / kIndexStride);
        const std::size_t i = std::size_t(local % kIndexStride);
        QJsonObject o = i < block.size() ? QJsonDocument::fromJson(block[i]).object() : QJsonObject{};
        const std::int64_t ns = o.value(QLatin1String("capture_ns")).toInteger();
        if (firstNs < 0 && !o.isEmpty())
            firstNs = ns;
        if (o.isEmpty())
            o.insert(QStringLiteral("missing"), true); // one line per frame, also for a frame without telemetry
        o.insert(QStringLiteral("frame"), QJsonValue(qint64(f - from)));
        if (!o.contains(QLatin1String("missing")))
            o.insert(QStringLiteral("t_s"), double(ns - firstNs) / 1e9);
        side.write(QJsonDocument(o).toJson(QJsonDocument::Compact) + '\n');
    }
    side.close();
    QFile::remove(videoPath);
    QFile::remove(sidecarPath);
    if (!QFile::rename(tmpVideo, videoPath) || !QFile::rename(side.fileName(), sidecarPath))
        return fail(QStringLiteral("cannot write %1").arg(videoPath));
    return true;
}

} // namespace sc::drivers
