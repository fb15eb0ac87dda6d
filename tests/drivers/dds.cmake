# A second DDS process for tests/drivers/tst_dds_bridge.cpp: dds_probe reads measured_js from the
# bridge over loopback (CYCLONEDDS_URI from the test: the bridge's own configuration) and prints
# each sample, so the samples really cross the network stack between two processes.
add_executable(dds_probe ${CMAKE_CURRENT_LIST_DIR}/dds_probe.cpp)
target_link_libraries(dds_probe PRIVATE Surgeon::ros2_types Surgeon::warnings)
set_target_properties(dds_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_dependencies(tst_dds_bridge dds_probe)
target_compile_definitions(tst_dds_bridge PRIVATE SURGEON_DDS_PROBE="${CMAKE_BINARY_DIR}/tests/dds_probe")
