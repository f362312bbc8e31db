# assess_core: the examiner (assess/assess.h). Depends on common_core only; cJSON is
# included only in assess_rules.c (the scenario's "assessment" object). No I/O, no clocks.
file(GLOB ASSESS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(assess_core STATIC ${ASSESS_SOURCES})
target_include_directories(assess_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(assess_core PUBLIC common_core PRIVATE PkgConfig::CJSON ${MATH_LIBRARY})
crane_target_warnings(assess_core)
