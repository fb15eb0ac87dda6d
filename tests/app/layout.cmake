# Screen sizes: the offscreen platform given a screen of a real size (tests/app/screens/*.json,
# with the device pixel ratio of a 4K monitor at 200 %).
set_tests_properties(tst_window_placement PROPERTIES ENVIRONMENT
    "QT_QPA_PLATFORM=offscreen:configfile=${CMAKE_CURRENT_SOURCE_DIR}/app/screens/1920x1080.json;QT_LOGGING_RULES=qt.qpa.*=false")

# tst_layout once per screen size (the plain registration is the 1280×720 one).
foreach(size 1280x720 1920x1080 3840x2160)
  if(size STREQUAL "1280x720")
    set(test_name tst_layout)
  else()
    set(test_name tst_layout_${size})
    add_test(NAME ${test_name} COMMAND tst_layout)
  endif()
  set_tests_properties(${test_name} PROPERTIES TIMEOUT 300 LABELS app ENVIRONMENT
      "QT_QPA_PLATFORM=offscreen:configfile=${CMAKE_CURRENT_SOURCE_DIR}/app/screens/${size}.json;QT_LOGGING_RULES=qt.qpa.*=false")
endforeach()
