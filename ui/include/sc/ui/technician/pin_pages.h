#pragma once
/// \file pin_pages.h
/// The two PIN pages of the technician screen: PinPage, shown while the screen is locked (enter
/// the PIN, Unlock), and ChangePinPage (current PIN, new PIN twice). They only take the entries
/// and show what the panel tells them: the check itself (Argon2id, on a worker thread), the
/// lock-out and the log belong to TechnicianPanel. Every entry field is cleared as soon as its
/// text has been taken.

#include <QWidget>

#include <array>

class QLabel;
class QLineEdit;
class QPushButton;

namespace sc::ui {

class PinPage final : public QWidget {
    Q_OBJECT
public:
    explicit PinPage(QWidget *parent = nullptr);

    /// Takes the entry (what Enter and Unlock do): emits submitted() with it and clears the field.
    void submit();
    /// While a check runs: the entry and the button are disabled, the message says so.
    void setBusy(bool busy);
    void showMessage(const QString &text, bool error);
    void clear();

    QLineEdit *edit() const { return m_edit; }                 ///< "pinEdit"
    QPushButton *unlockButton() const { return m_unlock; }     ///< "unlockButton"
    QLabel *message() const { return m_message; }              ///< "pinMessage"

signals:
    void submitted(const QString &pin);

private:
    QLineEdit *m_edit = nullptr;
    QPushButton *m_unlock = nullptr;
    QLabel *m_message = nullptr;
};

class ChangePinPage final : public QWidget {
    Q_OBJECT
public:
    explicit ChangePinPage(QWidget *parent = nullptr);

    /// Takes the three entries: emits submitted() with them and clears the fields.
    void submit();
    void setBusy(bool busy);
    void showMessage(const QString &text, bool error);
    /// Empty fields, \a note as the message (not an error), the focus on the current PIN.
    void reset(const QString &note = {});
    void clear();

    /// 0 current PIN, 1 new PIN, 2 new PIN again ("currentPinEdit", "newPinEdit", "repeatPinEdit").
    QLineEdit *edit(int i) const { return m_edits.at(static_cast<std::size_t>(i)); }
    QPushButton *okButton() const { return m_ok; }             ///< "changePinOkButton"
    QPushButton *cancelButton() const { return m_cancel; }     ///< "changePinCancelButton"
    QLabel *message() const { return m_message; }              ///< "changePinMessage"

signals:
    void submitted(const QString &currentPin, const QString &newPin, const QString &repeat);
    void cancelled();

private:
    std::array<QLineEdit *, 3> m_edits{};
    QPushButton *m_ok = nullptr;
    QPushButton *m_cancel = nullptr;
    QLabel *m_message = nullptr;
    bool m_busy = false;
};

} // namespace sc::ui
