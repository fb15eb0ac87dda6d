# The self-test measures real latencies (E-stop < 50 ms, PLC round trip p99 < 5 ms): it runs alone,
# not beside another test that loads the two cores.
set_tests_properties(tst_self_test PROPERTIES RUN_SERIAL TRUE)

# tst_console_e2e's clutch prompt talks to a fake spacenavd (the drivers area's test support).
target_link_libraries(tst_console_e2e PRIVATE surgeon_test_support_drivers)
