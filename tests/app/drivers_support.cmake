# App tests that use the drivers area's test support (tests/drivers/support/): a fake spacenavd
# for tst_console_e2e's clutch prompt, fingerprint() for tst_replay's "a recording is left alone".
target_link_libraries(tst_console_e2e PRIVATE surgeon_test_support_drivers)
target_link_libraries(tst_replay PRIVATE surgeon_test_support_drivers)
