#pragma once
/// \file repolish.h
/// Re-applies the style sheet to a widget after one of its dynamic properties changed ("invalid",
/// "error", "lampState"): Qt does not restyle on a property change by itself.

#include <QStyle>
#include <QWidget>

namespace sc::ui {

inline void repolish(QWidget *w)
{
    w->style()->unpolish(w);
    w->style()->polish(w);
}

} // namespace sc::ui
