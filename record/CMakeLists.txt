# record_core: the recording format (writer, reader, player). Depends on common_core for the
# world it re-simulates; zstd is included only in rec_zstd.c. No sockets, no clocks.
file(GLOB RECORD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(record_core STATIC ${RECORD_SOURCES})
target_include_directories(record_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(record_core PUBLIC common_core PRIVATE PkgConfig::ZSTD)
crane_target_warnings(record_core)
target_compile_options(record_core PRIVATE ${CRANE_CONVERSION_WARNINGS})
