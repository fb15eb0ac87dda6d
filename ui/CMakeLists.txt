# ui: widgets only. Everything it shows comes from drivers/ and core/ snapshots.
file(GLOB_RECURSE ui_sources CONFIGURE_DEPENDS src/*.cpp src/*.h include/sc/ui/*.h include/sc/ui/technician/*.h)
qt_add_library(surgeon_ui STATIC ${ui_sources})
add_library(Surgeon::ui ALIAS surgeon_ui)
set_target_properties(surgeon_ui PROPERTIES AUTOMOC ON)
target_include_directories(surgeon_ui PUBLIC include PRIVATE src)
target_link_libraries(surgeon_ui
    PUBLIC Surgeon::drivers Qt6::Widgets Qt6::Charts
    PRIVATE Surgeon::warnings)
