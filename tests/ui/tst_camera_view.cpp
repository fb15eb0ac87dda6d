// CameraView offscreen: the picture, letterboxed; NO SIGNAL with the reason when the source is
// lost and the picture again when it is back; STALE when frames stop without a loss; the
// overlay; no repaint while hidden. Grabs go to SURGEON_TEST_ARTIFACTS.
#include "sc/drivers/camera_source.h"
#include "sc/ui/camera_view.h"
#include "sc/drivers/synthetic_scene.h"

#include <cmath>

#include <QApplication>
#include <QRegularExpression>
#include <QSignalSpy>
#include <QTest>

using namespace std::chrono_literals;
using sc::drivers::CameraSettings;
using sc::drivers::CameraSource;
using sc::ui::CameraOverlay;
using sc::ui::CameraView;

namespace {

CameraSettings smallSynthetic()
{
    CameraSettings s;
    s.source = QStringLiteral("synthetic");
    s.width = 320;
    s.height = 240;
    s.fps = 30.0;
    return s;
}

/// Mean colour of a square around \a centre in \a image.
QColor meanColour(const QImage &image, QPoint centre, int half = 12)
{
    double r = 0, g = 0, b = 0;
    int n = 0;
    for (int y = centre.y() - half; y <= centre.y() + half; ++y) {
        for (int x = centre.x() - half; x <= centre.x() + half; ++x) {
            const QColor c = image.pixelColor(x, y);
            r += c.red();
            g += c.green();
            b += c.blue();
            ++n;
        }
    }
    return QColor(int(r / n), int(g / n), int(b / n));
}

bool isTissue(const QColor &c)
{
    return c.red() > c.green() + 40 && c.red() > c.blue() + 40;
}

int brightPixels(const QImage &image, const QRect &area)
{
    int n = 0;
    for (int y = area.top(); y <= area.bottom(); ++y)
        for (int x = area.left(); x <= area.right(); ++x)
            n += qGray(image.pixel(x, y)) > 128 ? 1 : 0;
    return n;
}

QImage grabTo(QWidget &w, const QString &name)
{
    const QImage img = w.grab().toImage();
    img.save(QStringLiteral(SURGEON_TEST_ARTIFACTS "/") + name);
    return img;
}

} // namespace

class TestCameraView : public QObject {
    Q_OBJECT
private slots:
    void noSourceSaysSo()
    {
        CameraView view;
        view.resize(400, 300);
        view.show();
        QVERIFY(QTest::qWaitForWindowExposed(&view));
        QCOMPARE(view.display(), CameraView::Display::NoSource);
        const QImage img = grabTo(view, QStringLiteral("camera-view-no-source.png"));
        QVERIFY(brightPixels(img, img.rect()) > 50); // the "NO CAMERA" text is there
    }

    void pictureThenNoSignalThenPicture()
    {
        CameraSource cam(smallSynthetic());
        CameraView view;
        view.resize(480, 360);
        view.setSource(&cam);
        view.show();
        QVERIFY(QTest::qWaitForWindowExposed(&view));
        QSignalSpy displays(&view, &CameraView::displayChanged);
        QVERIFY(cam.start());
        QTRY_COMPARE_WITH_TIMEOUT(view.display(), CameraView::Display::Picture, 5000);
        QVERIFY(view.noSignalText().isEmpty());
        QTest::qWait(200);
        QImage img = grabTo(view, QStringLiteral("camera-view-picture.png"));
        QVERIFY2(isTissue(meanColour(img, view.rect().center())), "the tissue is shown in the middle");
        QVERIFY(view.shownFrameIndex() > 0);

        QVERIFY(cam.simulateLoss(1500ms));
        QTRY_COMPARE_WITH_TIMEOUT(view.display(), CameraView::Display::NoSignal, 3000);
        QCOMPARE(view.noSignalText(), QStringLiteral("NO SIGNAL — simulated signal loss"));
        img = grabTo(view, QStringLiteral("camera-view-no-signal.png"));
        // Never the frozen picture: the middle is dark, the NO SIGNAL text is drawn (bright/red).
        const QColor middle = meanColour(img, QPoint(view.width() / 2, view.height() / 2 - 60), 6);
        QVERIFY2(!isTissue(meanColour(img, view.rect().center())), "no frozen frame");
        int redText = 0;
        for (int y = 0; y < img.height(); ++y)
            for (int x = 0; x < img.width(); ++x) {
                const QColor c = img.pixelColor(x, y);
                redText += c.red() > 200 && c.green() < 120 ? 1 : 0;
            }
        QVERIFY2(redText > 200, qPrintable(QString::number(redText)));
        QVERIFY(middle.lightness() < 140);
        QVERIFY(qGray(img.pixel(5, view.height() / 2)) < 40); // dark background

        QTRY_COMPARE_WITH_TIMEOUT(view.display(), CameraView::Display::Picture, 8000);
        QTest::qWait(200);
        img = grabTo(view, QStringLiteral("camera-view-picture-again.png"));
        QVERIFY(isTissue(meanColour(img, view.rect().center())));
        QVERIFY(displays.count() >= 3); // → Picture, → NoSignal, → Picture (maybe NoSignal first)
        QCOMPARE(displays.last().at(0).value<CameraView::Display>(), CameraView::Display::Picture);
    }

    void staleWhenFramesStop()
    {
        CameraSource cam(smallSynthetic());
        CameraView view;
        view.resize(480, 360);
        view.setSource(&cam);
        view.show();
        QVERIFY(QTest::qWaitForWindowExposed(&view));
        QVERIFY(cam.start());
        QTRY_COMPARE_WITH_TIMEOUT(view.display(), CameraView::Display::Picture, 5000);
        QVERIFY(cam.simulateStall(2000ms));
        QTRY_COMPARE_WITH_TIMEOUT(view.display(), CameraView::Display::Stale, 3000);
        QCOMPARE(cam.state(), CameraSource::State::Running); // the source does not know
        const QImage img = grabTo(view, QStringLiteral("camera-view-stale.png"));
        int yellow = 0;
        for (int y = 0; y < img.height(); ++y)
            for (int x = 0; x < img.width(); ++x) {
                const QColor c = img.pixelColor(x, y);
                yellow += c.red() > 200 && c.green() > 170 && c.blue() < 80 ? 1 : 0;
            }
        QVERIFY2(yellow > 100, qPrintable(QString::number(yellow))); // the STALE banner
        QTRY_COMPARE_WITH_TIMEOUT(view.display(), CameraView::Display::Picture, 5000);
    }

    void letterboxKeepsAspectRatio_data()
    {
        QTest::addColumn<QSize>("viewSize");
        QTest::addColumn<QRect>("expected");
        QTest::newRow("wide") << QSize(600, 240) << QRect(140, 0, 320, 240);
        QTest::newRow("tall") << QSize(320, 480) << QRect(0, 120, 320, 240);
        QTest::newRow("scaled up") << QSize(640, 480) << QRect(0, 0, 640, 480);
    }
    void letterboxKeepsAspectRatio()
    {
        QFETCH(QSize, viewSize);
        QFETCH(QRect, expected);
        CameraSource cam(smallSynthetic());
        CameraView view;
        view.resize(viewSize);
        view.setSource(&cam);
        view.show();
        QVERIFY(QTest::qWaitForWindowExposed(&view));
        QVERIFY(cam.start());
        QTRY_COMPARE_WITH_TIMEOUT(view.display(), CameraView::Display::Picture, 5000);
        QCOMPARE(view.imageRect(), expected);
        const QImage img = grabTo(view, QStringLiteral("camera-view-letterbox-%1x%2.png").arg(viewSize.width()).arg(viewSize.height()));
        QVERIFY(isTissue(meanColour(img, expected.center())));
        if (expected.left() > 20) // the bars beside the picture are black
            QVERIFY(qGray(img.pixel(expected.left() / 2, view.height() / 2)) < 10);
        if (expected.top() > 20)
            QVERIFY(qGray(img.pixel(view.width() / 2, expected.top() / 2)) < 10);
    }

    void overlayShowsStateDepthTipRecording()
    {
        CameraSource cam(smallSynthetic());
        CameraView view;
        view.resize(640, 480);
        view.setSource(&cam);
        CameraOverlay o;
        o.stateText = QStringLiteral("TELEOP");
        o.stateColor = QColor(0, 230, 0);
        o.insertion_mm = 42.5;
        o.tip_mm = {12.3, -4.5, 88.0};
        o.recording = true;
        o.recordingSeconds = 83.0;
        view.setOverlay(o);
        view.show();
        QVERIFY(QTest::qWaitForWindowExposed(&view));
        QVERIFY(cam.start());
        QTRY_COMPARE_WITH_TIMEOUT(view.display(), CameraView::Display::Picture, 5000);
        QTRY_VERIFY_WITH_TIMEOUT(cam.stats().measuredFps > 20.0, 5000);
        QTest::qWait(300);
        const QStringList lines = view.overlayLines();
        QVERIFY2(lines.contains(QStringLiteral("TELEOP")), qPrintable(lines.join(QLatin1Char('|'))));
        QVERIFY(lines.contains(QStringLiteral("REC 00:01:23")));
        QVERIFY(lines.contains(QStringLiteral("Insertion 42.5 mm")));
        QVERIFY(lines.contains(QStringLiteral("Tip X 12.3  Y -4.5  Z 88.0 mm")));
        bool fps = false;
        for (const QString &l : lines)
            fps |= QRegularExpression(QStringLiteral("^(2\\d|3[01])\\.\\d fps$")).match(l).hasMatch();
        QVERIFY2(fps, qPrintable(lines.join(QLatin1Char('|'))));
        const QImage img = grabTo(view, QStringLiteral("camera-view-overlay.png"));
        // Red recording dot in the top-right corner, green state text in the top-left.
        int red = 0;
        for (int y = 0; y < 40; ++y)
            for (int x = view.width() - 200; x < view.width(); ++x) {
                const QColor c = img.pixelColor(x, y);
                red += c.red() > 200 && c.green() < 60 && c.blue() < 60 ? 1 : 0;
            }
        QVERIFY2(red > 20, qPrintable(QString::number(red)));
        int green = 0;
        for (int y = 0; y < 40; ++y)
            for (int x = 0; x < 150; ++x) {
                const QColor c = img.pixelColor(x, y);
                green += c.green() > 180 && c.red() < 80 ? 1 : 0;
            }
        QVERIFY2(green > 20, qPrintable(QString::number(green)));

        o.recording = false;
        view.setOverlay(o);
        QVERIFY(!view.overlayLines().join(QLatin1Char(' ')).contains(QLatin1String("REC")));
    }

    void sceneMarkingsClearOfTheOverlay_data()
    {
        QTest::addColumn<QSize>("frame");
        QTest::addColumn<QSize>("view");
        // The console's camera area at 1280×720 and 1920×1080, a 4:3 camera, a narrow window.
        QTest::newRow("1280x720 in 822x556") << QSize(1280, 720) << QSize(822, 556);
        QTest::newRow("1920x1080 in 1460x900") << QSize(1920, 1080) << QSize(1460, 900);
        QTest::newRow("640x480 in 822x556") << QSize(640, 480) << QSize(822, 556);
        QTest::newRow("1280x720 in 560x420") << QSize(1280, 720) << QSize(560, 420);
    }
    void sceneMarkingsClearOfTheOverlay()
    {
        // The synthetic scene's frame number, time and index code sit where no overlay box does,
        // with every box shown (state, recording, frame rate, insertion, the longest tip text).
        QFETCH(QSize, frame);
        QFETCH(QSize, view);
        CameraSettings settings = smallSynthetic();
        settings.width = frame.width();
        settings.height = frame.height();
        CameraSource cam(settings);
        CameraView v;
        v.resize(view);
        v.setSource(&cam);
        CameraOverlay o;
        o.stateText = QStringLiteral("TELEOPERATION");
        o.insertion_mm = -123.4;
        o.tip_mm = {-300.0, -300.0, -300.0};
        o.recording = true;
        o.recordingSeconds = 3600.0 * 9;
        v.setOverlay(o);
        v.show();
        QVERIFY(QTest::qWaitForWindowExposed(&v));
        QVERIFY(cam.start());
        QTRY_COMPARE_WITH_TIMEOUT(v.display(), CameraView::Display::Picture, 5000);
        const QRect image = v.imageRect();
        const cv::Rect m = sc::drivers::SyntheticScene::markingsRect(frame.width(), frame.height());
        const double sx = double(image.width()) / frame.width(), sy = double(image.height()) / frame.height();
        const QRect markings(image.left() + int(m.x * sx), image.top() + int(m.y * sy), int(std::ceil(m.width * sx)),
                             int(std::ceil(m.height * sy)));
        QVERIFY(image.contains(markings));
        const QList<QRect> boxes = v.overlayRects();
        QCOMPARE(boxes.size(), 5);
        for (const QRect &b : boxes)
            QVERIFY2(!b.intersects(markings), qPrintable(QStringLiteral("overlay box %1,%2 %3x%4 covers the scene's markings %5,%6 %7x%8")
                                                              .arg(b.x()).arg(b.y()).arg(b.width()).arg(b.height())
                                                              .arg(markings.x()).arg(markings.y()).arg(markings.width()).arg(markings.height())));
        // The markings are really there: the index code decodes from the frame shown.
        QTRY_VERIFY_WITH_TIMEOUT(v.shownFrameIndex() > 0, 5000);
        grabTo(v, QStringLiteral("camera-view-markings-%1x%2.png").arg(view.width()).arg(view.height()));
    }

    void noRepaintWhileHidden()
    {
        CameraSource cam(smallSynthetic());
        CameraView view;
        view.resize(320, 240);
        view.setSource(&cam);
        view.show();
        QVERIFY(QTest::qWaitForWindowExposed(&view));
        QVERIFY(cam.start());
        QTRY_VERIFY_WITH_TIMEOUT(view.paintCount() > 10, 5000); // repaints with the frames
        view.hide();
        QTest::qWait(100);
        const auto paints = view.paintCount();
        const auto captured = cam.stats().framesCaptured;
        QTest::qWait(700);
        QVERIFY(cam.stats().framesCaptured > captured + 10);
        QCOMPARE(view.paintCount(), paints);
        // Hidden, the view still takes the latest frame: no drops are charged to it.
        const auto dropped = cam.stats().framesDropped;
        QTest::qWait(300);
        QVERIFY(cam.stats().framesDropped - dropped <= 2);
        view.show();
        QVERIFY(QTest::qWaitForWindowExposed(&view));
        QTRY_VERIFY(view.paintCount() > paints);
        QTRY_COMPARE(view.display(), CameraView::Display::Picture);
    }

    void detachAndStop()
    {
        auto cam = std::make_unique<CameraSource>(smallSynthetic());
        CameraView view;
        view.setSource(cam.get());
        view.show();
        QVERIFY(QTest::qWaitForWindowExposed(&view));
        QVERIFY(cam->start());
        QTRY_COMPARE_WITH_TIMEOUT(view.display(), CameraView::Display::Picture, 5000);
        cam->stop();
        QTRY_COMPARE(view.display(), CameraView::Display::NoSignal);
        QCOMPARE(view.noSignalText(), QStringLiteral("NO SIGNAL — camera stopped"));
        cam.reset(); // the view holds a QPointer: a deleted source is a NoSource view
        QTRY_COMPARE(view.display(), CameraView::Display::NoSource);
        view.setSource(nullptr);
        QCOMPARE(view.display(), CameraView::Display::NoSource);
    }
};

QTEST_MAIN(TestCameraView)
#include "tst_camera_view.moc"
