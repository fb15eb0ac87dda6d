cmake_minimum_required(VERSION 3.25)
project(SurgeonConsole VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Surgeon console for a spherical MIS robot")

option(SURGEON_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(SURGEON_BUILD_TESTS "Build the test suite" ON)
option(SURGEON_SANITIZE_TESTS "Build sanitizer test variants (ASan+UBSan)" ON)
option(SURGEON_TSAN "Build everything with ThreadSanitizer (scripts/test --tsan, build-tsan/)" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

if(SURGEON_TSAN)
  # Every target of the tree, so that both sides of a race are instrumented; the ASan variants
  # cannot be linked with it.
  set(SURGEON_SANITIZE_TESTS OFF CACHE BOOL "" FORCE)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

include(GNUInstallDirs)

# One INTERFACE target carries the language level and the warnings for every target.
add_library(surgeon_warnings INTERFACE)
add_library(Surgeon::warnings ALIAS surgeon_warnings)
target_compile_features(surgeon_warnings INTERFACE cxx_std_20)
target_compile_options(surgeon_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<$<BOOL:${SURGEON_WERROR}>:-Werror>)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Qt6 6.4 REQUIRED COMPONENTS Core Network Gui Widgets Charts Test)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus>=3.1.6)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium>=1.0.18)
# The session review reads containers without decoding (frame count of a killed recording).
pkg_check_modules(AVFORMAT REQUIRED IMPORTED_TARGET libavformat libavcodec libavutil)
find_library(SPNAV_LIBRARY spnav REQUIRED)
find_path(SPNAV_INCLUDE_DIR spnav.h REQUIRED)
find_package(X11 REQUIRED)
find_package(Threads REQUIRED)
# The ROS 2-compatible DDS bridge (docs/dds.md): Debian's cyclonedds-dev, and cyclonedds-tools for idlc.
find_package(CycloneDDS 0.10 REQUIRED)

add_subdirectory(core)
add_subdirectory(drivers)
add_subdirectory(ui)
add_subdirectory(app)

if(SURGEON_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

install(FILES resources/surgeon-console.desktop DESTINATION ${CMAKE_INSTALL_DATADIR}/applications)
install(FILES resources/icons/surgeon-console.svg
        DESTINATION ${CMAKE_INSTALL_DATADIR}/icons/hicolor/scalable/apps)
install(FILES resources/config/default-config.json
        DESTINATION ${CMAKE_INSTALL_DATADIR}/surgeon-console)
install(DIRECTORY resources/scenarios DESTINATION ${CMAKE_INSTALL_DATADIR}/surgeon-console
        OPTIONAL)
