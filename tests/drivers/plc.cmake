# PLC link (ICD-PLC v1): conformance of plc-sim as seen by a third-party Modbus client (mbpoll).
find_program(MBPOLL_PROGRAM mbpoll)
if(MBPOLL_PROGRAM AND TARGET plc-sim)
  add_test(NAME plc_mbpoll
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/drivers/plc_mbpoll_test.sh
                   $<TARGET_FILE:plc-sim> ${MBPOLL_PROGRAM})
  set_tests_properties(plc_mbpoll PROPERTIES TIMEOUT 90 LABELS "drivers")
else()
  message(STATUS "mbpoll or plc-sim not available: plc_mbpoll test not registered")
endif()
