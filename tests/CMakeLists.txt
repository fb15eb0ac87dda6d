# Every tests/<area>/tst_<name>.cpp is one Qt Test executable and one CTest test, run offscreen.
# Sources under tests/<area>/support/ are linked into every test of that area.
# An area may add tests of other kinds (scripts, sanitizer builds) in tests/<area>/*.cmake files,
# one per topic (e.g. tests/drivers/plc.cmake), each included here.
set(SURGEON_TEST_ARTIFACTS ${CMAKE_BINARY_DIR}/test-artifacts)
file(MAKE_DIRECTORY ${SURGEON_TEST_ARTIFACTS})

function(surgeon_add_qtest name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  set_target_properties(${name} PROPERTIES AUTOMOC ON RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_link_libraries(${name} PRIVATE ${T_LIBS} Qt6::Test Surgeon::warnings)
  target_compile_definitions(${name} PRIVATE
      SURGEON_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      SURGEON_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
      SURGEON_BUILD_DIR="${CMAKE_BINARY_DIR}"
      SURGEON_TEST_ARTIFACTS="${SURGEON_TEST_ARTIFACTS}")
  add_test(NAME ${name} COMMAND ${name})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set_tests_properties(${name} PROPERTIES
      ENVIRONMENT "QT_QPA_PLATFORM=offscreen;QT_LOGGING_RULES=qt.qpa.*=false"
      TIMEOUT ${T_TIMEOUT} LABELS "${T_LABELS}")
endfunction()

foreach(area core drivers ui app)
  file(GLOB support_sources CONFIGURE_DEPENDS ${area}/support/*.cpp ${area}/support/*.h)
  set(area_libs Surgeon::app)
  if(area STREQUAL "core")
    set(area_libs Surgeon::core Qt6::Core)
  endif()
  if(support_sources)
    add_library(surgeon_test_support_${area} STATIC ${support_sources})
    set_target_properties(surgeon_test_support_${area} PROPERTIES AUTOMOC ON)
    target_include_directories(surgeon_test_support_${area} PUBLIC ${area}/support)
    target_link_libraries(surgeon_test_support_${area} PUBLIC ${area_libs} Qt6::Test PRIVATE Surgeon::warnings)
    list(APPEND area_libs surgeon_test_support_${area})
  endif()
  file(GLOB test_sources CONFIGURE_DEPENDS ${area}/tst_*.cpp)
  foreach(src IN LISTS test_sources)
    get_filename_component(name ${src} NAME_WE)
    surgeon_add_qtest(${name} SOURCES ${src} LIBS ${area_libs} LABELS ${area})
  endforeach()
  file(GLOB extra_cmake CONFIGURE_DEPENDS ${area}/*.cmake)
  foreach(extra IN LISTS extra_cmake)
    include(${extra})
  endforeach()
endforeach()
