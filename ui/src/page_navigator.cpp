#include "sc/ui/page_navigator.h"

#include <QHBoxLayout>
#include <QKeySequence>
#include <QListWidget>
#include <QShortcut>
#include <QStackedWidget>

namespace sc::ui {
namespace {

/// "&Homing" → "Homing"; "&&" stays one "&".
QString withoutMnemonic(const QString &title)
{
    QString out;
    for (qsizetype i = 0; i < title.size(); ++i) {
        if (title[i] == QLatin1Char('&') && i + 1 < title.size())
            ++i;
        out += title[i];
    }
    return out;
}

/// The mnemonic's key ("&Homing" → Alt+H), or an empty sequence.
QKeySequence mnemonicOf(const QString &title)
{
    for (qsizetype i = 0; i + 1 < title.size(); ++i) {
        if (title[i] != QLatin1Char('&'))
            continue;
        if (title[i + 1] == QLatin1Char('&')) {
            ++i;
            continue;
        }
        return QKeySequence(QStringLiteral("Alt+") + title[i + 1].toUpper());
    }
    return {};
}

} // namespace

PageNavigator::PageNavigator(QWidget *parent) : QWidget(parent)
{
    auto *layout = new QHBoxLayout(this);
    layout->setContentsMargins(0, 0, 0, 0);
    layout->setSpacing(8);
    m_list = new QListWidget(this);
    m_list->setObjectName(QStringLiteral("pageList"));
    m_list->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
    m_list->setVerticalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
    m_list->setSizePolicy(QSizePolicy::Fixed, QSizePolicy::Expanding);
    m_list->setUniformItemSizes(true);
    m_stack = new QStackedWidget(this);
    layout->addWidget(m_list);
    layout->addWidget(m_stack, 1);
    connect(m_list, &QListWidget::currentRowChanged, this, [this](int row) {
        if (row < 0 || row >= m_stack->count())
            return;
        m_stack->setCurrentIndex(row);
        emit currentChanged(row);
    });
}

int PageNavigator::addPage(QWidget *page, const QString &title)
{
    const int index = m_stack->addWidget(page);
    m_titles << title;
    m_list->addItem(withoutMnemonic(title));
    // Wide enough for the longest title, never wider.
    const int widest = m_list->sizeHintForColumn(0);
    m_list->setFixedWidth(widest + 2 * m_list->frameWidth() + 24);
    if (const QKeySequence key = mnemonicOf(title); !key.isEmpty()) {
        auto *shortcut = new QShortcut(key, this);
        shortcut->setContext(Qt::WidgetWithChildrenShortcut);
        connect(shortcut, &QShortcut::activated, this, [this, page] { setCurrentWidget(page); });
    }
    if (m_list->currentRow() < 0)
        m_list->setCurrentRow(0);
    return index;
}

int PageNavigator::count() const { return m_stack->count(); }
int PageNavigator::indexOf(const QWidget *page) const { return m_stack->indexOf(page); }
QWidget *PageNavigator::page(int index) const { return m_stack->widget(index); }
QString PageNavigator::pageTitle(int index) const { return m_titles.value(index); }
int PageNavigator::currentIndex() const { return m_stack->currentIndex(); }
QWidget *PageNavigator::currentWidget() const { return m_stack->currentWidget(); }

void PageNavigator::setCurrentIndex(int index)
{
    if (index >= 0 && index < m_stack->count())
        m_list->setCurrentRow(index);
}

void PageNavigator::setCurrentWidget(QWidget *page)
{
    setCurrentIndex(m_stack->indexOf(page));
}

} // namespace sc::ui
