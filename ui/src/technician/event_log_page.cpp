#include "sc/ui/technician/event_log_page.h"

#include <QColor>
#include <QComboBox>
#include <QDateTime>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QItemSelectionModel>
#include <QJsonDocument>
#include <QScrollBar>
#include <QTableView>
#include <QVBoxLayout>

namespace sc::ui {

// ---------------------------------------------------------------- model

EventLogModel::EventLogModel(std::size_t capacity, QObject *parent) : QAbstractTableModel(parent), m_capacity(std::max<std::size_t>(1, capacity)) {}

void EventLogModel::append(const drivers::Event &event)
{
    if (m_events.size() >= m_capacity) {
        beginRemoveRows({}, 0, 0);
        m_events.pop_front();
        endRemoveRows();
    }
    const int row = static_cast<int>(m_events.size());
    beginInsertRows({}, row, row);
    m_events.push_back(event);
    endInsertRows();
    if (!m_origins.contains(event.source)) {
        m_origins << event.source;
        emit originSeen(event.source);
    }
}

int EventLogModel::rowCount(const QModelIndex &parent) const
{
    return parent.isValid() ? 0 : static_cast<int>(m_events.size());
}

int EventLogModel::columnCount(const QModelIndex &parent) const
{
    return parent.isValid() ? 0 : ColumnCount;
}

QVariant EventLogModel::data(const QModelIndex &index, int role) const
{
    if (!index.isValid() || index.row() >= rowCount())
        return {};
    const drivers::Event &e = event(index.row());
    switch (role) {
    case Qt::DisplayRole:
        switch (index.column()) {
        case TimeColumn: return QDateTime::fromMSecsSinceEpoch(e.wallMs).toString(QStringLiteral("HH:mm:ss.zzz"));
        case KindColumn: return QString::fromLatin1(drivers::toString(e.kind));
        case OriginColumn: return e.source;
        case MessageColumn: return e.message;
        }
        return {};
    case Qt::ToolTipRole:
        return index.column() == MessageColumn ? e.message : QVariant();
    case Qt::ForegroundRole:
        if (e.kind == drivers::EventKind::Fault)
            return QColor(0xff, 0x8a, 0x80);
        if (e.kind == drivers::EventKind::Config)
            return QColor(0xa5, 0xd6, 0xa7);
        return {};
    case KindRole: return static_cast<int>(e.kind);
    case OriginRole: return e.source;
    }
    return {};
}

QVariant EventLogModel::headerData(int section, Qt::Orientation orientation, int role) const
{
    if (orientation != Qt::Horizontal || role != Qt::DisplayRole)
        return {};
    switch (section) {
    case TimeColumn: return tr("Time");
    case KindColumn: return tr("Kind");
    case OriginColumn: return tr("Origin");
    case MessageColumn: return tr("Message");
    }
    return {};
}

// ---------------------------------------------------------------- filter

void EventFilterProxy::setKind(int kind)
{
    m_kind = kind;
    invalidateFilter();
}

void EventFilterProxy::setOrigin(const QString &origin)
{
    m_origin = origin;
    invalidateFilter();
}

void EventFilterProxy::setText(const QString &text)
{
    m_text = text.trimmed();
    invalidateFilter();
}

bool EventFilterProxy::filterAcceptsRow(int sourceRow, const QModelIndex &) const
{
    const auto *model = static_cast<const EventLogModel *>(sourceModel());
    const drivers::Event &e = model->event(sourceRow);
    if (m_kind >= 0 && static_cast<int>(e.kind) != m_kind)
        return false;
    if (!m_origin.isEmpty() && e.source != m_origin)
        return false;
    return m_text.isEmpty() || e.message.contains(m_text, Qt::CaseInsensitive) || e.source.contains(m_text, Qt::CaseInsensitive);
}

// ---------------------------------------------------------------- page

EventLogPage::EventLogPage(drivers::EventLog *log, QWidget *parent) : QWidget(parent)
{
    setObjectName(QStringLiteral("logPage"));
    m_model = new EventLogModel(drivers::EventLog::kRecent, this);
    m_proxy = new EventFilterProxy(this);
    m_proxy->setSourceModel(m_model);

    auto *layout = new QVBoxLayout(this);
    layout->setContentsMargins(0, 0, 0, 0);
    auto *filters = new QHBoxLayout;
    auto *kindLabel = new QLabel(tr("&Kind:"), this);
    m_kind = new QComboBox(this);
    m_kind->setObjectName(QStringLiteral("eventKindFilter"));
    m_kind->addItem(tr("All"), -1);
    for (auto kind : {drivers::EventKind::Transition, drivers::EventKind::Command, drivers::EventKind::Fault, drivers::EventKind::Operator,
                      drivers::EventKind::Link, drivers::EventKind::Config, drivers::EventKind::Info})
        m_kind->addItem(QString::fromLatin1(drivers::toString(kind)), static_cast<int>(kind));
    kindLabel->setBuddy(m_kind);
    auto *originLabel = new QLabel(tr("&Origin:"), this);
    m_origin = new QComboBox(this);
    m_origin->setObjectName(QStringLiteral("eventOriginFilter"));
    m_origin->addItem(tr("All"), QString());
    m_origin->setSizeAdjustPolicy(QComboBox::AdjustToContents);
    originLabel->setBuddy(m_origin);
    auto *textLabel = new QLabel(tr("&Find:"), this);
    m_text = new QLineEdit(this);
    m_text->setObjectName(QStringLiteral("eventTextFilter"));
    m_text->setPlaceholderText(tr("text in origin or message"));
    m_text->setClearButtonEnabled(true);
    textLabel->setBuddy(m_text);
    for (QWidget *w : std::initializer_list<QWidget *>{kindLabel, m_kind, originLabel, m_origin, textLabel})
        filters->addWidget(w);
    filters->addWidget(m_text, 1);
    layout->addLayout(filters);

    m_view = new QTableView(this);
    m_view->setObjectName(QStringLiteral("eventTable"));
    m_view->setModel(m_proxy);
    m_view->setAlternatingRowColors(true);
    m_view->setSelectionBehavior(QAbstractItemView::SelectRows);
    m_view->setEditTriggers(QAbstractItemView::NoEditTriggers);
    m_view->setWordWrap(false);
    m_view->verticalHeader()->hide();
    m_view->verticalHeader()->setDefaultSectionSize(m_view->fontMetrics().height() + 6);
    m_view->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
    m_view->horizontalHeader()->setStretchLastSection(true);
    // A long message is cut in its column, by design: it is whole in the tool tip and in the
    // detail line below the table (tst_layout accepts cut cells only where this is set).
    m_view->setProperty("cellsShownElsewhere", true);
    layout->addWidget(m_view, 1);
    m_detail = new QLabel(tr("Select an event to read it in full."), this);
    m_detail->setObjectName(QStringLiteral("eventDetail"));
    m_detail->setWordWrap(true);
    m_detail->setTextInteractionFlags(Qt::TextSelectableByMouse);
    layout->addWidget(m_detail);
    connect(m_view->selectionModel(), &QItemSelectionModel::currentRowChanged, this, &EventLogPage::showDetail);

    connect(m_kind, &QComboBox::currentIndexChanged, this, [this] { m_proxy->setKind(m_kind->currentData().toInt()); });
    connect(m_origin, &QComboBox::currentIndexChanged, this, [this] { m_proxy->setOrigin(m_origin->currentData().toString()); });
    connect(m_text, &QLineEdit::textChanged, m_proxy, &EventFilterProxy::setText);
    connect(m_model, &EventLogModel::originSeen, this, [this](const QString &origin) { m_origin->addItem(origin, origin); });

    if (log) {
        for (const drivers::Event &e : log->recent())
            add(e);
        connect(log, &drivers::EventLog::eventLogged, this, &EventLogPage::add);
    }
}

void EventLogPage::showDetail()
{
    const QModelIndex current = m_proxy->mapToSource(m_view->currentIndex());
    if (!current.isValid()) {
        m_detail->setText(tr("Select an event to read it in full."));
        return;
    }
    const drivers::Event &e = m_model->event(current.row());
    QString text = QStringLiteral("%1  %2  %3: %4")
                       .arg(QDateTime::fromMSecsSinceEpoch(e.wallMs).toString(QStringLiteral("yyyy-MM-dd HH:mm:ss.zzz")),
                            QString::fromLatin1(drivers::toString(e.kind)), e.source, e.message);
    if (!e.data.isEmpty())
        text += QStringLiteral("\n") + QString::fromUtf8(QJsonDocument(e.data).toJson(QJsonDocument::Compact));
    m_detail->setText(text);
}

void EventLogPage::add(const drivers::Event &event)
{
    // Follow the end of the log unless the technician scrolled up to read.
    const bool atEnd = !m_view->isVisible() || m_view->verticalScrollBar()->value() == m_view->verticalScrollBar()->maximum();
    m_model->append(event);
    if (atEnd && m_view->isVisible())
        m_view->scrollToBottom();
}

} // namespace sc::ui
