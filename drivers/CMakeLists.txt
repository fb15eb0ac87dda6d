# drivers: all I/O — configuration files, Modbus TCP (PLC), TCP (Pico), libspnav, OpenCV —
# with the real and the simulated implementations side by side behind the same interfaces.
# The ROS 2 message types on the wire (drivers/idl, written from the ROS 2 .msg definitions),
# generated at build time by Cyclone DDS's idlc into C, compiled once into a small library.
enable_language(C)
set(surgeon_idl builtin_interfaces std_msgs sensor_msgs geometry_msgs crtk_msgs)
list(TRANSFORM surgeon_idl PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/idl/ OUTPUT_VARIABLE surgeon_idl_files)
list(TRANSFORM surgeon_idl_files APPEND .idl)
idlc_generate(TARGET surgeon_ros2_idl FILES ${surgeon_idl_files} INCLUDES ${CMAKE_CURRENT_SOURCE_DIR}/idl
              DEFAULT_EXTENSIBILITY final)
add_library(surgeon_ros2_types STATIC)
add_library(Surgeon::ros2_types ALIAS surgeon_ros2_types)
# PRIVATE: the generated sources are compiled here only; their headers are public.
target_link_libraries(surgeon_ros2_types PRIVATE surgeon_ros2_idl PUBLIC CycloneDDS::ddsc)
target_include_directories(surgeon_ros2_types PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
set_target_properties(surgeon_ros2_types PROPERTIES POSITION_INDEPENDENT_CODE ON)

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
    PUBLIC Surgeon::core Surgeon::ros2_types Qt6::Core Qt6::Network ${OpenCV_LIBS} Threads::Threads
    PRIVATE Surgeon::warnings PkgConfig::MODBUS PkgConfig::SODIUM PkgConfig::AVFORMAT ${SPNAV_LIBRARY} X11::X11 m)
