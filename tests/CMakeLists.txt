# The rehearsals of tests/integration/test_scenario_rehearsals.c (scenarios/, docs/
# scenarios.md), one CTest entry each: test_scenario_rehearsals.NAME runs the program with
# the argument NAME. The program refuses a name it has not (exit 2) and fails every run when
# it has a rehearsal this list lacks, so neither list can drift from the other unseen.
set(test_scenario_rehearsals_CASES s0-tower-erection s1-tandem-beam s2-gantry-setdown
    s3-offshore-transfer s4-lr1600-critical-lift s5-knuckle-heave nccco-practice)

# Every tests/unit/test_*.c and tests/validation/test_*.c is one cmocka program, registered
# with CTest under its folder's label (a program with a NAME_CASES list: one entry per case,
# NAME.CASE). Tests run from the source tree so they find data.
function(crane_add_test_dir dir label)
    file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/test_*.c)
    foreach(src ${srcs})
        get_filename_component(name ${src} NAME_WE)
        add_executable(${name} ${src})
        target_link_libraries(${name} PRIVATE common_core ${CMOCKA_LIBRARY})
        # Network modules, where they exist: protocol_core, server_core, client_core; the
        # windowed client's sound synthesis (client_snd).
        foreach(lib assess_core record_core protocol_core server_core client_core client_snd)
            if(TARGET ${lib})
                target_link_libraries(${name} PRIVATE ${lib})
            endif()
        endforeach()
        crane_target_warnings(${name})
        target_compile_definitions(${name} PRIVATE
            CRANE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
            CRANE_BINARY_DIR="${PROJECT_BINARY_DIR}"
            CRANE_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
        # The rehearsals through the real server (tests/integration/test_scenario_*.c) are
        # the `scenario` label (ctest -L scenario), part of the normal run.
        set(lbl ${label})
        if(label STREQUAL "integration" AND name MATCHES "^test_scenario_")
            set(lbl scenario)
        endif()
        if(DEFINED ${name}_CASES)
            string(REPLACE ";" "," cases "${${name}_CASES}")
            target_compile_definitions(${name} PRIVATE CRANE_TEST_CASES="${cases}")
            foreach(case ${${name}_CASES})
                add_test(NAME ${name}.${case} COMMAND ${name} ${case}
                         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
                set_tests_properties(${name}.${case} PROPERTIES LABELS "${lbl}" TIMEOUT 600)
            endforeach()
        else()
            add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
            set_tests_properties(${name} PROPERTIES LABELS "${lbl}" TIMEOUT 600)
        endif()
    endforeach()
endfunction()

# Seconds a test took on this 2-core machine, as CTest's COST: `ctest -j` starts the long
# ones first, so none is left running alone at the end. A clean clone (CI) has no timing
# history of its own to sort by, and would start them in the order of the folders.
function(crane_test_costs)
    foreach(pair ${ARGN})
        string(REPLACE ":" ";" pair "${pair}")
        list(GET pair 0 name)
        list(GET pair 1 cost)
        if(TEST ${name})
            set_tests_properties(${name} PROPERTIES COST ${cost})
        endif()
    endforeach()
endfunction()

crane_add_test_dir(unit unit)
# test_server reads the WELCOME's scenario JSON as a client in another language would.
target_link_libraries(test_server PRIVATE PkgConfig::CJSON)
crane_add_test_dir(validation validation)
crane_add_test_dir(integration integration)
crane_test_costs(test_scenario_rehearsals.s4-lr1600-critical-lift:37
                 test_scenario_rehearsals.s0-tower-erection:33
                 test_scenario_rehearsals.nccco-practice:17
                 test_scenario_rehearsals.s2-gantry-setdown:9
                 test_scenario_rehearsals.s5-knuckle-heave:7
                 test_scenario_rehearsals.s1-tandem-beam:7
                 test_scenario_rehearsals.s3-offshore-transfer:5
                 test_debrief:42 test_session_pause:33
                 test_session_lossy:32 test_instructor_course:24 test_session_impaired:27
                 test_record:13 test_pendulum:10 test_server_handshake:5 test_session_catch_up:5
                 test_session_record:4)
# The lossy-link test (six viewers through 20 % loss, 30 s of real time) runs in the normal
# tree only, label slow: under ASan it took 77 s of the 10-minute budget, and the ASan tree's
# test_session_impaired and test_netproxy drive the same proxy, loss and retransmit paths.
# Its 10-minute soak is in `make bench`.
if(TEST test_session_lossy)
    set_tests_properties(test_session_lossy PROPERTIES LABELS "integration;slow")
endif()
# Helpers of the integration tests (proxy, harness), linked into them.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/integration/CMakeLists.txt)
    add_subdirectory(integration)
endif()

# Benchmarks: built with the tests, run by `make bench`, never by ctest. The ASan tree of
# `make test` leaves them out (CRANE_BENCH=OFF), as it leaves out the render tests
# (CRANE_RENDER_TESTS=OFF): it runs neither, and building them was a minute of the budget.
option(CRANE_BENCH "Build the benchmarks (make bench)" ON)
option(CRANE_RENDER_TESTS "Build the render tests (tests/render, under Xvfb)" ON)
if(CRANE_BENCH)
    add_executable(bench_step bench/bench_step.c)
    target_link_libraries(bench_step PRIVATE common_core)
    crane_target_warnings(bench_step)

    # The recording figures (make bench): bytes per operating hour, open and seek times.
    add_executable(bench_record bench/bench_record.c)
    target_link_libraries(bench_record PRIVATE record_core common_core)
    crane_target_warnings(bench_record)
endif()

# Fuzz targets (clang, -DCRANE_FUZZ=ON): every tests/fuzz/fuzz_*.c is a libFuzzer program.
# CTest runs each briefly on its seed corpus (label fuzz); `make fuzz` runs them longer.
if(CRANE_FUZZ)
    file(GLOB fuzz_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_*.c)
    foreach(src ${fuzz_srcs})
        get_filename_component(name ${src} NAME_WE)
        string(REPLACE "fuzz_" "" area ${name})
        add_executable(${name} ${src})
        target_link_libraries(${name} PRIVATE common_core record_core assess_core)
        if(TARGET protocol_core)
            target_link_libraries(${name} PRIVATE protocol_core)
        endif()
        target_link_options(${name} PRIVATE -fsanitize=fuzzer)
        crane_fuzz_instrument(${name})
        crane_target_warnings(${name})
        set(corpus ${CMAKE_CURRENT_BINARY_DIR}/corpus-${name})
        add_test(NAME ${name}
                 COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1
                         sh -c "rm -rf '${corpus}' && mkdir -p '${corpus}' && cp -r '${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${area}/.' '${corpus}/' 2>/dev/null; exec '$<TARGET_FILE:${name}>' -max_total_time=10 -max_len=16384 '${corpus}'")
        set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT 120)
    endforeach()
endif()

# Refusing broken scenario files is also part of the validation suite.
if(TARGET test_scenario)
    set_tests_properties(test_scenario PROPERTIES LABELS "unit;validation")
endif()

# crane-sim end to end, as a user runs it.
add_test(NAME test_crane_sim_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_crane_sim.sh $<TARGET_FILE:crane-sim> ${PROJECT_SOURCE_DIR})
set_tests_properties(test_crane_sim_cli PROPERTIES LABELS "unit" TIMEOUT 300)

# Network benchmarks (make bench): a real crane-server and many client_core bots in one
# process; see docs/benchmarks.md.
if(CRANE_BENCH AND TARGET client_core)
    add_executable(bench_net bench/bench_net.c bench/bench_udp.c)
    target_link_libraries(bench_net PRIVATE client_core protocol_core common_core
                          PkgConfig::ENET m)
    crane_target_warnings(bench_net)
endif()

# The windowed client's frame time and start-up (make bench, docs/benchmarks.md): needs a
# display; scripts/bench.sh starts Xvfb when there is none.
if(CRANE_BENCH AND TARGET client_gfx)
    add_executable(bench_frame bench/bench_frame.c)
    target_link_libraries(bench_frame PRIVATE client_gfx client_core common_core m)
    crane_target_warnings(bench_frame)
    add_dependencies(bench_frame crane-server crane-client)
endif()

# Render tests of the windowed client (label render), under Xvfb with Mesa llvmpipe.
if(CRANE_RENDER_TESTS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/render/CMakeLists.txt)
    add_subdirectory(render)
endif()
