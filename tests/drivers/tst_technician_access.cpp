// The technician PIN and its lock-out, at the level where they decide: Argon2id hashes (libsodium),
// the PIN rules, the lock-out policy with a fixed clock (5 wrong → 5 min, doubling, capped), its
// persistence across instances (a restart), a corrupt or hostile state file (fail closed), a clock
// set backwards, and the security warnings of a configuration.
#include "sc/drivers/config.h"
#include "sc/drivers/technician_access.h"

#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QTemporaryDir>
#include <QTest>

#include <chrono>

using namespace std::chrono_literals;
using sc::drivers::PinCost;
using sc::drivers::PinPolicy;
using sc::drivers::TechnicianAccess;
using R = TechnicianAccess::Result;

namespace {

const QString kPin = QStringLiteral("482915");

sc::drivers::TechnicianSettings settings(int maxAttempts = 5, int lockoutS = 300)
{
    sc::drivers::TechnicianSettings s;
    s.pinHash = *sc::drivers::hashPin(kPin, PinCost::cheapest());
    s.maxAttempts = maxAttempts;
    s.lockoutS = lockoutS;
    return s;
}

const TechnicianAccess::Clock::time_point t0 = TechnicianAccess::Clock::time_point{} + 1'800'000'000s;

void writeFile(const QString &path, const QByteArray &data)
{
    QFile f(path);
    QVERIFY(f.open(QIODevice::WriteOnly | QIODevice::Truncate));
    QCOMPARE(f.write(data), data.size());
}

} // namespace

class TestTechnicianAccess : public QObject {
    Q_OBJECT
private slots:
    void hashIsArgon2idWithItsOwnSaltAndParameters()
    {
        const auto a = sc::drivers::hashPin(kPin, PinCost::cheapest());
        const auto b = sc::drivers::hashPin(kPin, PinCost::cheapest());
        QVERIFY(a && b);
        QVERIFY2(a->startsWith(QStringLiteral("$argon2id$v=19$m=8,t=1,p=1$")), qPrintable(*a));
        QVERIFY2(*a != *b, "two hashes of one PIN share a salt");
        QVERIFY(sc::drivers::isPinHash(*a));
        QVERIFY(sc::drivers::verifyPin(*a, kPin));
        QVERIFY(sc::drivers::verifyPin(*b, kPin));
        QVERIFY(!sc::drivers::verifyPin(*a, QStringLiteral("482916")));
        QVERIFY(!sc::drivers::verifyPin(*a, QString()));
        // Malformed hashes verify nothing and are not taken for hashes.
        for (const QString &bad : {QString(), QStringLiteral("fc40e31f6b05ae5a87e32b57c0892d13744a4026d2d829db9c0322b76a8b0517"),
                                   QStringLiteral("$argon2i$v=19$m=8,t=1,p=1$abc$def"), QStringLiteral("$argon2id$v=19$m=8,t=1,p=1$$"),
                                   a->left(a->size() - 4) + QStringLiteral("$x y")}) {
            QVERIFY2(!sc::drivers::isPinHash(bad), qPrintable(bad));
            QVERIFY(!sc::drivers::verifyPin(bad, kPin));
        }
    }

    void standardCostIsTheShippedOne()
    {
        // What the console writes, and the shipped default: libsodium MODERATE (3 passes, 256 MiB).
        const QString shipped = sc::drivers::ConfigStore::defaults().technician.pinHash;
        QVERIFY2(shipped.startsWith(QStringLiteral("$argon2id$v=19$m=262144,t=3,p=1$")), qPrintable(shipped));
        QVERIFY(sc::drivers::verifyPin(shipped, PinPolicy::defaultPin()));
        QCOMPARE(PinCost::standard().memLimitBytes, std::size_t{256} << 20);
        QCOMPARE(PinCost::standard().opsLimit, 3ULL);
    }

    void newPinRules_data()
    {
        QTest::addColumn<QString>("pin");
        QTest::addColumn<QString>("reason");
        QTest::newRow("ok, 6 digits") << "975310" << "";
        QTest::newRow("ok, 12 digits") << "975310975310" << "";
        QTest::newRow("5 digits") << "97531" << "at least 6 digits";
        QTest::newRow("empty") << "" << "at least 6 digits";
        QTest::newRow("13 digits") << "9753109753101" << "at most 12 digits";
        QTest::newRow("letters") << "97531a" << "digits only";
        QTest::newRow("space") << "975 310" << "digits only";
        QTest::newRow("arabic-indic digits") << QString::fromUtf8("٩٧٥٣١٠") << "digits only";
        QTest::newRow("the default") << PinPolicy::defaultPin() << "default PIN";
    }
    void newPinRules()
    {
        QFETCH(QString, pin);
        QFETCH(QString, reason);
        const QString why = PinPolicy::checkNewPin(pin);
        if (reason.isEmpty())
            QVERIFY2(why.isEmpty(), qPrintable(why));
        else
            QVERIFY2(why.contains(reason), qPrintable(why));
    }

    void lockOutAfterFiveThenDoubling()
    {
        TechnicianAccess access(settings());
        for (int i = 1; i <= 4; ++i) {
            const auto o = access.verify(QStringLiteral("000000"), t0);
            QCOMPARE(o.result, R::Wrong);
            QCOMPARE(o.attemptsLeft, 5 - i);
        }
        auto o = access.verify(QStringLiteral("000000"), t0);
        QCOMPARE(o.result, R::Locked);
        QVERIFY(o.lockedNow);
        QCOMPARE(o.secondsLeft, 300);
        // Locked: even the right PIN is refused, and no hash is computed (not lockedNow again).
        o = access.verify(kPin, t0 + 299s);
        QCOMPARE(o.result, R::Locked);
        QVERIFY(!o.lockedNow);
        QCOMPARE(o.secondsLeft, 1);
        // After the lock-out five more wrong entries lock for twice as long, then four times.
        for (int round = 1; round <= 2; ++round) {
            const auto t = t0 + 300s + round * 100'000s;
            for (int i = 0; i < 4; ++i)
                QCOMPARE(access.verify(QStringLiteral("000000"), t).result, R::Wrong);
            o = access.verify(QStringLiteral("000000"), t);
            QCOMPARE(o.result, R::Locked);
            QCOMPARE(o.secondsLeft, 300 << round);
        }
        // A good entry clears the doubling.
        QCOMPARE(access.verify(kPin, t0 + 1'000'000s).result, R::Accepted);
        QCOMPARE(access.lockouts(), 0);
        for (int i = 0; i < 5; ++i)
            o = access.verify(QStringLiteral("000000"), t0 + 1'000'001s);
        QCOMPARE(o.secondsLeft, 300);
    }

    void lockOutIsCappedAtADay()
    {
        TechnicianAccess access(settings(1, 3600));
        auto t = t0;
        int last = 0;
        for (int i = 0; i < 12; ++i) {
            const auto o = access.verify(QStringLiteral("000000"), t);
            QCOMPARE(o.result, R::Locked);
            QVERIFY(o.secondsLeft <= TechnicianAccess::kMaxLockoutS);
            QVERIFY(o.secondsLeft >= last);
            last = o.secondsLeft;
            t += std::chrono::seconds(o.secondsLeft);
        }
        QCOMPARE(last, TechnicianAccess::kMaxLockoutS);
    }

    void stateSurvivesARestart()
    {
        QTemporaryDir dir;
        const QString path = dir.filePath(QStringLiteral("sub/technician-access.json"));
        {
            TechnicianAccess a(settings(), path);
            QCOMPARE(a.load(t0), QString());
            for (int i = 0; i < 3; ++i)
                QCOMPARE(a.verify(QStringLiteral("000000"), t0).result, R::Wrong);
            QCOMPARE(a.persistError(), QString());
        }
        QVERIFY(QFileInfo::exists(path));
        QCOMPARE(QFileInfo(path).permissions() & (QFileDevice::ReadGroup | QFileDevice::ReadOther | QFileDevice::WriteOther),
                 QFileDevice::Permissions{});
        {
            TechnicianAccess b(settings(), path);
            QCOMPARE(b.load(t0 + 10s), QString());
            QCOMPARE(b.attemptsLeft(), 2); // the restart did not clear the count
            QCOMPARE(b.verify(QStringLiteral("000000"), t0 + 10s).result, R::Wrong);
            QCOMPARE(b.verify(QStringLiteral("000000"), t0 + 10s).result, R::Locked);
        }
        TechnicianAccess c(settings(), path);
        QCOMPARE(c.load(t0 + 20s), QString());
        QCOMPARE(c.secondsLocked(t0 + 20s), 290); // nor the lock-out
        QCOMPARE(c.verify(kPin, t0 + 20s).result, R::Locked);
        QCOMPARE(c.verify(kPin, t0 + 310s).result, R::Accepted);
        TechnicianAccess d(settings(), path);
        QCOMPARE(d.load(t0 + 311s), QString());
        QCOMPARE(d.attemptsLeft(), 5);
        QCOMPARE(d.lockouts(), 0);
    }

    void hostileStateFileFailsClosed_data()
    {
        QTest::addColumn<QByteArray>("content");
        QTest::newRow("not JSON") << QByteArray("garbage{");
        QTest::newRow("empty") << QByteArray();
        QTest::newRow("negative count") << QByteArray(R"({"wrong":-1,"lockouts":0,"locked_for_s":0,"locked_until_ms":0})");
        QTest::newRow("count as text") << QByteArray(R"({"wrong":"0","lockouts":0,"locked_for_s":0,"locked_until_ms":0})");
        QTest::newRow("missing key") << QByteArray(R"({"wrong":0,"lockouts":0})");
        QTest::newRow("fractional") << QByteArray(R"({"wrong":0.5,"lockouts":0,"locked_for_s":0,"locked_until_ms":0})");
        QTest::newRow("huge lock") << QByteArray(R"({"wrong":0,"lockouts":0,"locked_for_s":99999999,"locked_until_ms":0})");
        QTest::newRow("10 kB") << QByteArray(10000, ' ');
    }
    void hostileStateFileFailsClosed()
    {
        QFETCH(QByteArray, content);
        QTemporaryDir dir;
        const QString path = dir.filePath(QStringLiteral("technician-access.json"));
        writeFile(path, content);
        TechnicianAccess a(settings(), path);
        const QString warning = a.load(t0);
        QVERIFY2(warning.contains(QStringLiteral("locked for 300 s")), qPrintable(warning));
        QCOMPARE(a.verify(kPin, t0 + 1s).result, R::Locked);
        // The file was rewritten in good form: after the lock-out all is normal again.
        TechnicianAccess b(settings(), path);
        QCOMPARE(b.load(t0 + 2s), QString());
        QCOMPARE(b.verify(kPin, t0 + 301s).result, R::Accepted);
    }

    void stateFileNotARegularFileFailsClosed()
    {
        QTemporaryDir dir;
        const QString path = dir.filePath(QStringLiteral("technician-access.json"));
        QVERIFY(QDir(dir.path()).mkdir(QStringLiteral("technician-access.json")));
        TechnicianAccess a(settings(), path);
        QVERIFY(a.load(t0).contains(QStringLiteral("cannot be read")));
        QCOMPARE(a.verify(kPin, t0).result, R::Locked);
    }

    void clockSetBackwardsDoesNotLengthenALockOut()
    {
        QTemporaryDir dir;
        const QString path = dir.filePath(QStringLiteral("technician-access.json"));
        {
            TechnicianAccess a(settings(1, 300), path);
            QCOMPARE(a.verify(QStringLiteral("000000"), t0).result, R::Locked);
        }
        TechnicianAccess b(settings(1, 300), path);
        QCOMPARE(b.load(t0 - 86'400s), QString()); // the clock went back a day
        QCOMPARE(b.secondsLocked(t0 - 86'400s), 300);
        QCOMPARE(b.verify(kPin, t0 - 86'400s + 300s).result, R::Accepted);
    }

    void noPinConfiguredUnlocksNothing()
    {
        TechnicianAccess none{sc::drivers::TechnicianSettings{}};
        QCOMPARE(none.verify(QString(), t0).result, R::NotConfigured);
        QCOMPARE(none.verify(PinPolicy::defaultPin(), t0).result, R::NotConfigured);
    }

    void changePinChecksTheOldOneAndTheRules()
    {
        TechnicianAccess a(settings());
        auto c = a.changePin(QStringLiteral("000000"), QStringLiteral("975310"), QStringLiteral("975310"), t0, PinCost::cheapest());
        QVERIFY(!c.ok);
        QCOMPARE(c.check.result, R::Wrong);
        QCOMPARE(a.attemptsLeft(), 4); // a wrong current PIN counts like a wrong login
        c = a.changePin(kPin, QStringLiteral("975310"), QStringLiteral("975311"), t0, PinCost::cheapest());
        QVERIFY(!c.ok);
        QVERIFY(c.reason.contains(QStringLiteral("differ")));
        c = a.changePin(kPin, QStringLiteral("975310"), QStringLiteral("975310"), t0, PinCost::cheapest());
        QVERIFY2(c.ok, qPrintable(c.reason));
        QVERIFY(sc::drivers::verifyPin(c.newHash, QStringLiteral("975310")));
        QVERIFY(!sc::drivers::verifyPin(c.newHash, kPin));
    }

    void securityWarningsName_data()
    {
        QTest::addColumn<bool>("defaultPin");
        QTest::addColumn<bool>("defaultToken");
        QTest::addColumn<bool>("noPin");
        QTest::newRow("shipped") << true << true << false;
        QTest::newRow("pin changed") << false << true << false;
        QTest::newRow("token changed") << true << false << false;
        QTest::newRow("both changed") << false << false << false;
        QTest::newRow("no pin") << false << false << true;
    }
    void securityWarningsName()
    {
        QFETCH(bool, defaultPin);
        QFETCH(bool, defaultToken);
        QFETCH(bool, noPin);
        sc::drivers::Config c = sc::drivers::ConfigStore::defaults();
        if (!defaultPin)
            c.technician.pinHash = noPin ? QString() : settings().pinHash;
        if (!defaultToken)
            c.pico.token = QStringLiteral("a-site-specific-token");
        const QString text = sc::drivers::securityWarnings(c).join(QLatin1Char('\n'));
        QCOMPARE(text.contains(QStringLiteral("default technician PIN")), defaultPin);
        QCOMPARE(text.contains(QStringLiteral("default Pico token")), defaultToken);
        QCOMPARE(text.contains(QStringLiteral("No technician PIN")), noPin);
        QVERIFY(!text.contains(c.pico.token)); // never the token itself
    }
};

QTEST_GUILESS_MAIN(TestTechnicianAccess)
#include "tst_technician_access.moc"
