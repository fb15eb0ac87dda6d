# drivers: all I/O — configuration files, Modbus TCP (PLC), TCP (Pico), libspnav, OpenCV —
# with the real and the simulated implementations side by side behind the same interfaces.
file(GLOB_RECURSE drivers_sources CONFIGURE_DEPENDS src/*.cpp src/*.h include/sc/drivers/*.h)
qt_add_library(surgeon_drivers STATIC ${drivers_sources})
add_library(Surgeon::drivers ALIAS surgeon_drivers)
qt_add_resources(surgeon_drivers surgeon_resources
    PREFIX /surgeon
    BASE ${PROJECT_SOURCE_DIR}/resources
    FILES ${PROJECT_SOURCE_DIR}/resources/config/default-config.json
          ${PROJECT_SOURCE_DIR}/resources/icons/surgeon-console.svg)
set_target_properties(surgeon_drivers PROPERTIES AUTOMOC ON)
target_include_directories(surgeon_drivers PUBLIC include PRIVATE src ${SPNAV_INCLUDE_DIR})
target_link_libraries(surgeon_drivers
    PUBLIC Surgeon::core Qt6::Core Qt6::Network ${OpenCV_LIBS} Threads::Threads
    PRIVATE Surgeon::warnings PkgConfig::MODBUS PkgConfig::SODIUM PkgConfig::AVFORMAT ${SPNAV_LIBRARY} X11::X11 m)
