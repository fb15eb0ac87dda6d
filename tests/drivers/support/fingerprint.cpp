#include "fingerprint.h"

#include <QCryptographicHash>
#include <QDateTime>
#include <QDirIterator>
#include <QFile>
#include <QFileInfo>

QMap<QString, QString> fingerprint(const QString &dir)
{
    QMap<QString, QString> out;
    QDirIterator it(dir, QDir::Files | QDir::Hidden, QDirIterator::Subdirectories);
    while (it.hasNext()) {
        const QString path = it.next();
        QFile f(path);
        if (!f.open(QIODevice::ReadOnly))
            continue;
        QCryptographicHash h(QCryptographicHash::Sha256);
        h.addData(&f);
        out.insert(path, QString::fromLatin1(h.result().toHex()) + QLatin1Char(' ')
                             + QString::number(QFileInfo(path).lastModified().toMSecsSinceEpoch()));
    }
    return out;
}
