# client/: the client core (client_core, reused by the headless bot and the windowed client)
# and the crane-client program. ENet is included only in cl_net.c.
if(TARGET protocol_core)
    add_library(client_core STATIC
        cl_client.c
        cl_events.c
        cl_format.c
        cl_interp.c
        cl_net.c
        cl_ring.c)
    target_include_directories(client_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(client_core PUBLIC protocol_core common_core PRIVATE PkgConfig::ENET)
    crane_target_warnings(client_core)

    add_executable(crane-client main.c headless.c)
    target_link_libraries(crane-client PRIVATE client_core)
    crane_target_warnings(crane-client)
endif()
