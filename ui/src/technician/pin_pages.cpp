#include "sc/ui/technician/pin_pages.h"

#include "repolish.h"
#include "sc/drivers/technician_access.h"

#include <QGridLayout>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QRegularExpressionValidator>
#include <QVBoxLayout>

namespace sc::ui {
namespace {

/// A masked digits-only entry of at most \a maxDigits, kept out of input-method prediction.
QLineEdit *makePinEdit(const QString &objectName, int maxDigits, const QString &accessibleName, QWidget *parent)
{
    auto *edit = new QLineEdit(parent);
    edit->setObjectName(objectName);
    edit->setEchoMode(QLineEdit::Password);
    edit->setMaxLength(maxDigits);
    edit->setValidator(new QRegularExpressionValidator(QRegularExpression(QStringLiteral("[0-9]{0,%1}").arg(maxDigits)), edit));
    edit->setInputMethodHints(Qt::ImhDigitsOnly | Qt::ImhSensitiveData | Qt::ImhNoPredictiveText);
    edit->setAccessibleName(accessibleName);
    return edit;
}

QLabel *makeHeading(const QString &text, QWidget *parent)
{
    auto *heading = new QLabel(text, parent);
    heading->setProperty("role", QStringLiteral("heading"));
    heading->setAlignment(Qt::AlignCenter);
    return heading;
}

QLabel *makeMessage(const QString &objectName, QWidget *parent)
{
    auto *message = new QLabel(parent);
    message->setObjectName(objectName);
    message->setAlignment(Qt::AlignCenter);
    message->setWordWrap(true);
    message->setProperty("error", false);
    return message;
}

void setMessage(QLabel *message, const QString &text, bool error)
{
    message->setProperty("error", error);
    message->setText(text);
    repolish(message);
}

/// \a inner centred between two stretches.
QHBoxLayout *centred(QLayout *inner)
{
    auto *row = new QHBoxLayout;
    row->addStretch(1);
    row->addLayout(inner);
    row->addStretch(1);
    return row;
}

} // namespace

// ---------------------------------------------------------------- PinPage

PinPage::PinPage(QWidget *parent) : QWidget(parent)
{
    setObjectName(QStringLiteral("technicianPinPage"));
    auto *outer = new QVBoxLayout(this);
    outer->addStretch(1);
    outer->addWidget(makeHeading(tr("Technician access"), this));
    auto *label = new QLabel(tr("Enter the technician &PIN and press Enter:"), this);
    label->setAlignment(Qt::AlignCenter);
    outer->addWidget(label);

    auto *row = new QHBoxLayout;
    m_edit = makePinEdit(QStringLiteral("pinEdit"), 12, tr("Technician PIN"), this);
    m_edit->setAlignment(Qt::AlignCenter);
    label->setBuddy(m_edit);
    row->addWidget(m_edit);
    m_unlock = new QPushButton(tr("&Unlock"), this);
    m_unlock->setObjectName(QStringLiteral("unlockButton"));
    row->addWidget(m_unlock);
    outer->addLayout(centred(row));

    m_message = makeMessage(QStringLiteral("pinMessage"), this);
    outer->addWidget(m_message);
    outer->addStretch(2);

    connect(m_edit, &QLineEdit::returnPressed, this, &PinPage::submit);
    connect(m_unlock, &QPushButton::clicked, this, &PinPage::submit);
}

void PinPage::submit()
{
    if (!m_edit->isEnabled())
        return;
    const QString pin = m_edit->text();
    m_edit->clear();
    emit submitted(pin);
}

void PinPage::setBusy(bool busy)
{
    m_edit->setEnabled(!busy);
    m_unlock->setEnabled(!busy);
    if (busy)
        setMessage(m_message, tr("Checking the PIN…"), false);
}

void PinPage::showMessage(const QString &text, bool error)
{
    setMessage(m_message, text, error);
}

void PinPage::clear()
{
    m_edit->clear();
}

// ---------------------------------------------------------------- ChangePinPage

ChangePinPage::ChangePinPage(QWidget *parent) : QWidget(parent)
{
    setObjectName(QStringLiteral("changePinPage"));
    auto *outer = new QVBoxLayout(this);
    outer->addStretch(1);
    outer->addWidget(makeHeading(tr("Change the technician PIN"), this));
    auto *hint = new QLabel(tr("%1 to %2 digits; not the default PIN. The new PIN is saved in the configuration file.")
                                .arg(drivers::PinPolicy::kMinDigits).arg(drivers::PinPolicy::kMaxDigits), this);
    hint->setAlignment(Qt::AlignCenter);
    hint->setWordWrap(true);
    outer->addWidget(hint);

    auto *grid = new QGridLayout;
    const char *names[] = {"currentPinEdit", "newPinEdit", "repeatPinEdit"};
    const QString labels[] = {tr("&Current PIN:"), tr("&New PIN:"), tr("New PIN &again:")};
    for (int i = 0; i < 3; ++i) {
        auto *label = new QLabel(labels[i], this);
        auto *edit = makePinEdit(QLatin1String(names[i]), drivers::PinPolicy::kMaxDigits, labels[i], this);
        edit->setMinimumWidth(240);
        label->setBuddy(edit);
        grid->addWidget(label, i, 0, Qt::AlignRight);
        grid->addWidget(edit, i, 1);
        m_edits[static_cast<std::size_t>(i)] = edit;
        // Enter moves to the next field; on the last one it submits.
        connect(edit, &QLineEdit::returnPressed, this, [this, i] {
            if (i < 2)
                m_edits[static_cast<std::size_t>(i + 1)]->setFocus();
            else
                submit();
        });
    }
    outer->addLayout(centred(grid));

    auto *buttons = new QHBoxLayout;
    m_ok = new QPushButton(tr("Change PIN"), this);
    m_ok->setObjectName(QStringLiteral("changePinOkButton"));
    m_cancel = new QPushButton(tr("Cancel"), this);
    m_cancel->setObjectName(QStringLiteral("changePinCancelButton"));
    buttons->addWidget(m_ok);
    buttons->addWidget(m_cancel);
    outer->addLayout(centred(buttons));
    m_message = makeMessage(QStringLiteral("changePinMessage"), this);
    outer->addWidget(m_message);
    outer->addStretch(2);

    connect(m_ok, &QPushButton::clicked, this, &ChangePinPage::submit);
    connect(m_cancel, &QPushButton::clicked, this, [this] {
        if (m_busy)
            return;
        clear();
        emit cancelled();
    });
}

void ChangePinPage::submit()
{
    if (m_busy)
        return;
    const QString current = m_edits[0]->text(), next = m_edits[1]->text(), repeat = m_edits[2]->text();
    clear();
    emit submitted(current, next, repeat);
}

void ChangePinPage::setBusy(bool busy)
{
    m_busy = busy;
    m_ok->setEnabled(!busy);
    for (QLineEdit *e : m_edits)
        e->setEnabled(!busy);
    if (busy)
        setMessage(m_message, tr("Checking and hashing…"), false);
}

void ChangePinPage::showMessage(const QString &text, bool error)
{
    setMessage(m_message, text, error);
}

void ChangePinPage::reset(const QString &note)
{
    clear();
    setMessage(m_message, note, false);
    m_edits[0]->setFocus();
}

void ChangePinPage::clear()
{
    for (QLineEdit *e : m_edits)
        e->clear();
}

} // namespace sc::ui
