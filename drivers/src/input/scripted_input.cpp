#include "sc/drivers/scripted_input.h"

#include <QFile>
#include <QFileInfo>
#include <QRegularExpression>
#include <QStringList>
#include <QTimer>

#include <cmath>

namespace sc::drivers {

namespace {

const char *const kAxisNames[6] = {"x", "y", "z", "rx", "ry", "rz"};

ScriptError lineError(int line, const QString &message)
{
    return ScriptError{line, message, {}};
}

} // namespace

QString ScriptError::text() const
{
    QString where = source;
    if (line > 0)
        where += (where.isEmpty() ? QStringLiteral("line %1") : QStringLiteral(":%1")).arg(line);
    return where.isEmpty() ? message : where + QStringLiteral(": ") + message;
}

ScriptedInput::ScriptedInput(QObject *parent) : InputSource(parent), m_timer(new QTimer(this))
{
    m_timer->setSingleShot(true);
    m_timer->setTimerType(Qt::PreciseTimer);
    connect(m_timer, &QTimer::timeout, this, &ScriptedInput::step);
}

ScriptedInput::~ScriptedInput() = default;

std::variant<std::vector<ScriptStep>, ScriptError> ScriptedInput::parse(const QString &text)
{
    static const QRegularExpression ws(QStringLiteral("\\s+"));
    static const QRegularExpression hex(QStringLiteral("^(0[xX])?([0-9a-fA-F]{1,8})$"));
    std::vector<ScriptStep> steps;
    const QStringList lines = text.split(QLatin1Char('\n'));
    qint64 previous = -1;
    for (int i = 0; i < lines.size(); ++i) {
        const int lineNo = i + 1;
        QString line = lines[i];
        if (const qsizetype hash = line.indexOf(QLatin1Char('#')); hash >= 0)
            line.truncate(hash);
        line = line.trimmed();
        if (line.isEmpty())
            continue;
        const QStringList f = line.split(ws, Qt::SkipEmptyParts);
        if (f.size() != 8)
            return lineError(lineNo, QStringLiteral("expected 8 fields (t_ms x y z rx ry rz buttons_hex), got %1")
                                         .arg(f.size()));
        ScriptStep s;
        s.line = lineNo;
        bool ok = false;
        const qint64 t = f[0].toLongLong(&ok);
        if (!ok)
            return lineError(lineNo, QStringLiteral("t_ms \"%1\" is not an integer number of milliseconds").arg(f[0]));
        if (t < 0)
            return lineError(lineNo, QStringLiteral("t_ms %1 is negative").arg(t));
        if (t < previous)
            return lineError(lineNo, QStringLiteral("t_ms %1 is before the previous sample's %2 (times must not decrease)")
                                         .arg(t).arg(previous));
        previous = t;
        s.at = std::chrono::milliseconds(t);
        for (int a = 0; a < 6; ++a) {
            const double v = f[a + 1].toDouble(&ok);
            if (!ok || !std::isfinite(v))
                return lineError(lineNo, QStringLiteral("%1 \"%2\" is not a number").arg(QLatin1String(kAxisNames[a]), f[a + 1]));
            if (v < -1.0 || v > 1.0)
                return lineError(lineNo, QStringLiteral("%1 = %2 is outside [-1, 1]").arg(QLatin1String(kAxisNames[a]), f[a + 1]));
            s.axes[a] = v;
        }
        const QRegularExpressionMatch m = hex.match(f[7]);
        if (!m.hasMatch())
            return lineError(lineNo, QStringLiteral("buttons \"%1\" is not a hexadecimal mask of at most 8 digits").arg(f[7]));
        s.buttons = m.captured(2).toUInt(&ok, 16);
        steps.push_back(s);
    }
    if (steps.empty())
        return ScriptError{0, QStringLiteral("the script has no samples"), {}};
    return steps;
}

std::optional<ScriptError> ScriptedInput::loadFile(const QString &path)
{
    QFile file(path);
    if (!file.open(QIODevice::ReadOnly | QIODevice::Text))
        return ScriptError{0, QStringLiteral("cannot read: %1").arg(file.errorString()), path};
    auto parsed = parse(QString::fromUtf8(file.readAll()));
    if (auto *err = std::get_if<ScriptError>(&parsed)) {
        err->source = path;
        return *err;
    }
    setScript(std::get<std::vector<ScriptStep>>(std::move(parsed)));
    m_name = QStringLiteral("Scripted input (%1)").arg(QFileInfo(path).fileName());
    return std::nullopt;
}

void ScriptedInput::setScript(std::vector<ScriptStep> steps)
{
    stop();
    m_steps = std::move(steps);
}

bool ScriptedInput::start()
{
    m_timer->stop();
    if (m_steps.empty())
        return false;
    m_next = 0;
    m_playing = true;
    m_clock.start();
    emit stateChanged(InputLinkState::Connected, QStringLiteral("playing %1 samples").arg(m_steps.size()));
    scheduleNext();
    return true;
}

void ScriptedInput::stop()
{
    m_timer->stop();
    if (!m_playing)
        return;
    m_playing = false;
    neutralise();
    emit stateChanged(InputLinkState::Disconnected, QStringLiteral("stopped"));
}

std::chrono::milliseconds ScriptedInput::elapsed() const
{
    return std::chrono::milliseconds(m_clock.isValid() ? m_clock.elapsed() : 0);
}

InputSample ScriptedInput::latest() const
{
    return m_latest.get();
}

QString ScriptedInput::name() const
{
    return m_name;
}

InputLinkState ScriptedInput::state() const
{
    return m_playing ? InputLinkState::Connected : InputLinkState::Disconnected;
}

void ScriptedInput::scheduleNext()
{
    if (m_next >= m_steps.size()) {
        m_playing = false;
        neutralise();
        emit stateChanged(InputLinkState::Disconnected, QStringLiteral("script finished"));
        emit finished();
        return;
    }
    const qint64 wait = m_steps[m_next].at.count() - m_clock.elapsed();
    m_timer->start(static_cast<int>(std::max<qint64>(0, wait)));
}

void ScriptedInput::step()
{
    // Publish every step that is due (a timer that fires early just re-arms for the rest).
    while (m_next < m_steps.size() && m_steps[m_next].at.count() <= m_clock.elapsed()) {
        const ScriptStep &st = m_steps[m_next++];
        const InputSample before = m_latest.get();
        InputSample s = before;
        s.time = std::chrono::steady_clock::now();
        s.axes = st.axes;
        s.buttons = st.buttons;
        s = m_latest.publish(s);
        const std::uint32_t changed = s.buttons ^ before.buttons;
        for (int b = 0; b < 32; ++b) {
            if ((changed >> b) & 1U)
                emit buttonChanged(b, (s.buttons >> b) & 1U);
        }
        emit sampleReceived(s);
    }
    scheduleNext();
}

void ScriptedInput::neutralise()
{
    InputSample s;
    std::uint32_t released = 0;
    if (!m_latest.neutralise(&s, &released))
        return;
    for (int b = 0; b < 32; ++b) {
        if ((released >> b) & 1U)
            emit buttonChanged(b, false);
    }
    emit sampleReceived(s);
}

} // namespace sc::drivers
