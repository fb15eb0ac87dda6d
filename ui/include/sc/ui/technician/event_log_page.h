#pragma once
/// \file event_log_page.h
/// The technician's "Event log" page: the console's recent events (at most EventLog::kRecent) on
/// a table model, filtered by kind, by origin and by text through a proxy — a technician looks
/// for the faults of one source in a long log.

#include "sc/drivers/event_log.h"

#include <QAbstractTableModel>
#include <QSortFilterProxyModel>
#include <QWidget>

#include <deque>

class QComboBox;
class QLabel;
class QLineEdit;
class QTableView;

namespace sc::ui {

/// The events, oldest first, bounded to \a capacity (the oldest dropped).
class EventLogModel final : public QAbstractTableModel {
    Q_OBJECT
public:
    enum Column { TimeColumn, KindColumn, OriginColumn, MessageColumn, ColumnCount };
    enum Role { KindRole = Qt::UserRole + 1, OriginRole };

    explicit EventLogModel(std::size_t capacity = drivers::EventLog::kRecent, QObject *parent = nullptr);

    void append(const drivers::Event &event);
    const drivers::Event &event(int row) const { return m_events.at(static_cast<std::size_t>(row)); }
    /// Every origin seen, in the order first seen.
    const QStringList &origins() const { return m_origins; }

    int rowCount(const QModelIndex &parent = {}) const override;
    int columnCount(const QModelIndex &parent = {}) const override;
    QVariant data(const QModelIndex &index, int role = Qt::DisplayRole) const override;
    QVariant headerData(int section, Qt::Orientation orientation, int role = Qt::DisplayRole) const override;

signals:
    void originSeen(const QString &origin);

private:
    std::size_t m_capacity;
    std::deque<drivers::Event> m_events;
    QStringList m_origins;
};

/// Rows of one kind (or all), one origin (or all), containing a text (in origin or message).
class EventFilterProxy final : public QSortFilterProxyModel {
    Q_OBJECT
public:
    using QSortFilterProxyModel::QSortFilterProxyModel;
    void setKind(int kind);          ///< a drivers::EventKind as int; -1 all
    void setOrigin(const QString &origin); ///< "" all
    void setText(const QString &text);

protected:
    bool filterAcceptsRow(int sourceRow, const QModelIndex &sourceParent) const override;

private:
    int m_kind = -1;
    QString m_origin;
    QString m_text;
};

class EventLogPage final : public QWidget {
    Q_OBJECT
public:
    /// Shows \a log's recent events and follows it (\a log may be null: an empty page).
    explicit EventLogPage(drivers::EventLog *log, QWidget *parent = nullptr);

    EventLogModel *model() const { return m_model; }
    EventFilterProxy *proxy() const { return m_proxy; }
    QTableView *view() const { return m_view; }             ///< "eventTable"
    QComboBox *kindFilter() const { return m_kind; }        ///< "eventKindFilter"
    QComboBox *originFilter() const { return m_origin; }    ///< "eventOriginFilter"
    QLineEdit *textFilter() const { return m_text; }        ///< "eventTextFilter"
    /// The selected event in full (time, kind, origin, message, details), word-wrapped: the
    /// table's message column may cut a long message ("eventDetail").
    QLabel *detail() const { return m_detail; }

private:
    void add(const drivers::Event &event);
    void showDetail();

    EventLogModel *m_model = nullptr;
    EventFilterProxy *m_proxy = nullptr;
    QTableView *m_view = nullptr;
    QComboBox *m_kind = nullptr;
    QComboBox *m_origin = nullptr;
    QLineEdit *m_text = nullptr;
    QLabel *m_detail = nullptr;
};

} // namespace sc::ui
