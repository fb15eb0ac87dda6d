#pragma once
/// \file fingerprint.h
/// What a test compares to prove that a directory was left alone: every file's SHA-256 and
/// modification time.

#include <QMap>
#include <QString>

/// Every file under \a dir (recursively, hidden ones too): path → "sha256 mtime-ms".
QMap<QString, QString> fingerprint(const QString &dir);
