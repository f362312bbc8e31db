# Helpers of the integration tests, added by tests/CMakeLists.txt after the tests of this
# folder are defined (add_subdirectory(integration) or include(integration/CMakeLists.txt)):
#  - crane_itest: the UDP impairment proxy (tests/support/netproxy.c) and the process
#    harness (harness.c), linked into every tests/integration/test_*.c;
#  - crane-udp-proxy: the proxy as a program, for trying a client on a bad link by hand.
# The tests start the real crane-server and crane-client, so they depend on them.
if(TARGET client_core AND TARGET server_core)
    find_package(Threads REQUIRED)
    add_library(crane_itest STATIC ${CMAKE_CURRENT_LIST_DIR}/../support/netproxy.c
                ${CMAKE_CURRENT_LIST_DIR}/harness.c)
    target_include_directories(crane_itest PUBLIC ${CMAKE_CURRENT_LIST_DIR}
                               ${CMAKE_CURRENT_LIST_DIR}/../support)
    target_link_libraries(crane_itest PUBLIC client_core PkgConfig::CJSON Threads::Threads
                          ${MATH_LIBRARY})
    target_compile_definitions(crane_itest PRIVATE
        CRANE_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
    crane_target_warnings(crane_itest)

    add_executable(crane-udp-proxy ${CMAKE_CURRENT_LIST_DIR}/crane_udp_proxy.c)
    target_link_libraries(crane-udp-proxy PRIVATE crane_itest)
    crane_target_warnings(crane-udp-proxy)

    file(GLOB itests CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/test_*.c)
    foreach(src ${itests})
        get_filename_component(name ${src} NAME_WE)
        if(TARGET ${name})
            target_link_libraries(${name} PRIVATE crane_itest)
            add_dependencies(${name} crane-server crane-client crane-sim crane-udp-proxy)
        endif()
    endforeach()
    # test_debrief reads Chromium's screenshot with the windowed client's PNG reader.
    if(TARGET test_debrief AND TARGET client_gfx)
        target_link_libraries(test_debrief PRIVATE client_gfx)
        target_compile_definitions(test_debrief PRIVATE CRANE_HAVE_PNG=1)
    endif()
endif()
