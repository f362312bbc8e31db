# protocol_core: the wire format between crane-server and its clients (no sockets, no
# clocks, no allocation). Depends on common_core for the simulation types only.
add_library(protocol_core STATIC
    bits.c
    catch_up.c
    cookie.c
    errors.c
    messages.c
    snapshot.c)
target_include_directories(protocol_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(protocol_core PUBLIC common_core)
crane_target_warnings(protocol_core)
target_compile_options(protocol_core PRIVATE ${CRANE_CONVERSION_WARNINGS})
