# App tests that use the drivers area's test support (tests/drivers/support/): a fake spacenavd
# for tst_console_e2e's clutch prompt, fingerprint() for tst_replay's "a recording is left alone",
# TestInput for tst_merged_input.
target_link_libraries(tst_console_e2e PRIVATE surgeon_test_support_drivers)
target_link_libraries(tst_replay PRIVATE surgeon_test_support_drivers)
target_link_libraries(tst_merged_input PRIVATE surgeon_test_support_drivers)
