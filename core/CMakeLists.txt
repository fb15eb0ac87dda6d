# core: pure maths and state logic. Links Eigen and nothing else: no Qt, no I/O, no clocks.
file(GLOB_RECURSE core_sources CONFIGURE_DEPENDS src/*.cpp include/sc/core/*.h)
add_library(surgeon_core STATIC ${core_sources})
add_library(Surgeon::core ALIAS surgeon_core)
target_include_directories(surgeon_core PUBLIC include)
target_link_libraries(surgeon_core PUBLIC Eigen3::Eigen PRIVATE Surgeon::warnings)
set_target_properties(surgeon_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
