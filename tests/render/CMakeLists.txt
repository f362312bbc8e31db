# Render tests (label render): the windowed crane-client under Xvfb with Mesa llvmpipe,
# checked through its screenshots against a live crane-server and scripted headless clients,
# or a replay session of a recording crane-sim made (test_render_replay).
# Each test program runs inside its own `xvfb-run -a`; the images stay in
# ${CMAKE_CURRENT_BINARY_DIR}/images as artifacts. Needs client_gfx (GLFW + libepoxy) and
# xvfb-run (scripts/deps.sh); skipped with a message otherwise.
# Under the ASan build, LeakSanitizer reports ~112 bytes that Mesa's llvmpipe (JIT code,
# "<unknown module>", so no suppression can name it) never frees; leak detection is off
# for these tests only (ASan's other checks stay on).
find_program(XVFB_RUN xvfb-run)
if(TARGET client_gfx AND TARGET crane_itest AND XVFB_RUN)
    file(GLOB render_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
    foreach(src ${render_tests})
        get_filename_component(name ${src} NAME_WE)
        add_executable(${name} ${src})
        target_link_libraries(${name} PRIVATE client_gfx client_core crane_itest ${CMOCKA_LIBRARY}
                              ${MATH_LIBRARY})
        target_compile_definitions(${name} PRIVATE
            CRANE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
            CRANE_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
            CRANE_RENDER_OUT="${CMAKE_CURRENT_BINARY_DIR}/images")
        crane_target_warnings(${name})
        add_dependencies(${name} crane-server crane-client crane-sim) # crane-sim: recordings
        add_test(NAME ${name}
                 COMMAND ${CMAKE_COMMAND} -E env LIBGL_ALWAYS_SOFTWARE=1 GALLIUM_DRIVER=llvmpipe
                         ASAN_OPTIONS=detect_leaks=0
                         ${XVFB_RUN} -a -s "-screen 0 1280x720x24 -noreset" $<TARGET_FILE:${name}>
                 WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
        set_tests_properties(${name} PROPERTIES LABELS render TIMEOUT 240)
    endforeach()
    crane_test_costs(test_render_lost:25 test_render_lobby:18 test_render_deductions:16
                     test_render:5)
else()
    message(STATUS "render tests off: need client_gfx (GLFW, libepoxy), crane_itest and xvfb-run")
endif()
