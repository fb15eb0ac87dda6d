# Screen sizes: the offscreen platform given a screen of a real size (tests/app/screens/*.json,
# with the device pixel ratio of a 4K monitor at 200 %).
set_tests_properties(tst_window_placement PROPERTIES ENVIRONMENT
    "QT_QPA_PLATFORM=offscreen:configfile=${CMAKE_CURRENT_SOURCE_DIR}/app/screens/1920x1080.json;QT_LOGGING_RULES=qt.qpa.*=false")
