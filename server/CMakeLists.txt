# server_core: the server's logic (sessions, handshake, authority, flood filter) and its
# network loop; crane-server is main.c on top. ENet is included only in sv_net.c, sv_udp.c
# (which replaces ENet's two socket calls) and sv_pool.c (its allocator), libuv only in
# sv_net.c, SQLite only in sv_catalog.c (the catalog of recordings), libsodium only in sv_cookie.c
# (the handshake's keyed hash). Recordings are written
# (sv_record.c) and replayed (sv_replay.c) through record_core. Needs protocol_core:
# until the protocol module exists nothing here is built.
if(TARGET protocol_core)
    add_library(server_core STATIC
        sv_args.c
        sv_assess.c
        sv_catalog.c
        sv_codes.c
        sv_cookie.c
        sv_debrief.c
        sv_input.c
        sv_library.c
        sv_limiter.c
        sv_net.c
        sv_pool.c
        sv_record.c
        sv_replay.c
        sv_server.c
        sv_session.c
        sv_udp.c)
    target_include_directories(server_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(server_core PUBLIC protocol_core record_core assess_core common_core
                          PRIVATE PkgConfig::LIBUV PkgConfig::ENET PkgConfig::SQLITE3
                                  PkgConfig::SODIUM)
    crane_target_warnings(server_core)
    # The project's scenarios/ is the library when --scenarios is not given and the
    # working directory has none.
    target_compile_definitions(server_core PRIVATE
        CRANE_DEFAULT_SCENARIOS="${PROJECT_SOURCE_DIR}/scenarios")

    add_executable(crane-server main.c)
    target_link_libraries(crane-server PRIVATE server_core)
    crane_target_warnings(crane-server)
endif()
