# app: main() of each executable, and the wiring that picks real or simulated drivers.
file(GLOB app_lib_sources CONFIGURE_DEPENDS src/*.cpp src/*.h)
qt_add_library(surgeon_app STATIC ${app_lib_sources})
add_library(Surgeon::app ALIAS surgeon_app)
set_target_properties(surgeon_app PROPERTIES AUTOMOC ON)
target_include_directories(surgeon_app PUBLIC src)
target_link_libraries(surgeon_app PUBLIC Surgeon::ui PRIVATE Surgeon::warnings)
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE SURGEON_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT SURGEON_GIT_REVISION)
  set(SURGEON_GIT_REVISION "unknown")
endif()
target_compile_definitions(surgeon_app PUBLIC SURGEON_VERSION="${PROJECT_VERSION}")
# The revision the self-test report names (as of the last CMake configure).
set_source_files_properties(src/self_test.cpp PROPERTIES COMPILE_DEFINITIONS SURGEON_GIT_REVISION="${SURGEON_GIT_REVISION}")

qt_add_executable(surgeon-console main.cpp)
target_link_libraries(surgeon-console PRIVATE Surgeon::app Surgeon::warnings)

file(GLOB bench_sources CONFIGURE_DEPENDS bench/*.cpp bench/*.h)
add_executable(surgeon-bench ${bench_sources})
target_link_libraries(surgeon-bench PRIVATE Surgeon::app Surgeon::warnings)

# Further executables (plc-sim, pico-sim, …) each come with a tools/<name>.cpp.
file(GLOB tool_sources CONFIGURE_DEPENDS tools/*.cpp)
foreach(src IN LISTS tool_sources)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE Surgeon::app Surgeon::warnings)
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endforeach()

install(TARGETS surgeon-console surgeon-bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
