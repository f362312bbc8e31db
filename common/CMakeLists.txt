# common_core: the deterministic simulation. Depends on cJSON (scenario loader) and libm only.
file(GLOB COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(common_core STATIC ${COMMON_SOURCES})
target_include_directories(common_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(common_core PRIVATE PkgConfig::CJSON PUBLIC ${MATH_LIBRARY})
crane_target_warnings(common_core)
