# The self-test measures real latencies (E-stop < 50 ms, PLC round trip p99 < 5 ms): it runs alone,
# not beside another test that loads the two cores.
set_tests_properties(tst_self_test PROPERTIES RUN_SERIAL TRUE)

