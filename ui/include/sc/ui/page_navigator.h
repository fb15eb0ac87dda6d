#pragma once
/// \file page_navigator.h
/// Pages chosen from a list at the side: every page's name is in sight at once (a tab bar of
/// eight tabs needs scroll arrows at 1280×720). A title may carry a mnemonic ("&Homing": Alt+H
/// opens the page), shown without the ampersand.

#include <QString>
#include <QWidget>

class QListWidget;
class QStackedWidget;

namespace sc::ui {

class PageNavigator final : public QWidget {
    Q_OBJECT
public:
    explicit PageNavigator(QWidget *parent = nullptr);

    /// Appends \a page under \a title; returns its index.
    int addPage(QWidget *page, const QString &title);
    int count() const;
    int indexOf(const QWidget *page) const;
    QWidget *page(int index) const;
    /// The title as given, mnemonic included ("&Homing").
    QString pageTitle(int index) const;

    int currentIndex() const;
    QWidget *currentWidget() const;
    void setCurrentIndex(int index);
    void setCurrentWidget(QWidget *page);

    QListWidget *list() const { return m_list; } ///< "pageList"

signals:
    void currentChanged(int index);

private:
    QListWidget *m_list = nullptr;
    QStackedWidget *m_stack = nullptr;
    QStringList m_titles;
};

} // namespace sc::ui
