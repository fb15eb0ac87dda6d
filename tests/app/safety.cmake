# Safety case (docs/safety/README.md): hazard_trace parses the hazard log docs/safety/hazards.md
# and fails when a row's mitigation or evidence does not exist: a test function that is not a
# private slot of its tests/**/tst_*.cpp, a suite CTest does not run, a scenario that is missing
# or run by no test. It reads the sources and this build directory's CTestTestfile.cmake files
# when it runs, so editing the log needs no rebuild.
surgeon_add_qtest(hazard_trace
    SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/safety/hazard_trace.cpp
            ${CMAKE_CURRENT_SOURCE_DIR}/safety/hazard_log.cpp
            ${CMAKE_CURRENT_SOURCE_DIR}/safety/hazard_log.h
    LIBS Qt6::Core
    LABELS app safety)
target_compile_definitions(hazard_trace PRIVATE SURGEON_BUILD_DIR="${CMAKE_BINARY_DIR}")
