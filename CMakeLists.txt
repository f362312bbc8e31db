cmake_minimum_required(VERSION 3.20)
project(crane_rehearsal C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(CRANE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CRANE_FUZZ "Build libFuzzer targets (needs clang)" OFF)
# -Werror is for the project's own builds and CI; a packager whose newer compiler warns of
# something new turns it off with -DCRANE_WERROR=OFF and keeps the warnings as warnings.
option(CRANE_WERROR "Treat warnings as errors on the project's own targets" ON)

find_package(PkgConfig REQUIRED)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
pkg_check_modules(LIBUV REQUIRED IMPORTED_TARGET libuv)
pkg_check_modules(ENET REQUIRED IMPORTED_TARGET libenet)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
find_library(CMOCKA_LIBRARY cmocka REQUIRED)
find_library(MATH_LIBRARY m)

# Warnings for the project's own targets; third-party headers are included as system headers.
set(CRANE_WARNINGS
    -Wall -Wextra -Wpedantic -Wshadow -Wstrict-prototypes -Wmissing-prototypes
    -Wformat=2 -Wvla)
if(CRANE_WERROR)
    list(APPEND CRANE_WARNINGS -Werror)
endif()
# Protocol code packs bits into narrow fields: truncation there is a real bug class.
set(CRANE_CONVERSION_WARNINGS -Wconversion -Wsign-conversion)

if(CRANE_SANITIZE)
    add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
    add_link_options(-fsanitize=address,undefined)
endif()
# The fuzzers' coverage and ASan+UBSan go into the libraries the fuzz targets drive and into
# the targets (crane_fuzz_instrument()); the rest of this clang tree is compiled plainly, for
# clang's warnings, and links the sanitizers' runtime those libraries need. Instrumenting
# everything made it the slowest of make test's four builds (5.7 min of 13.5 on a busy
# machine) for code no fuzz target runs.
if(CRANE_FUZZ)
    set(CRANE_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
    add_link_options(-fsanitize=address,undefined)
endif()
function(crane_fuzz_instrument target)
    if(CRANE_FUZZ)
        target_compile_options(${target} PRIVATE ${CRANE_FUZZ_FLAGS})
    endif()
endfunction()

# The build id written into recordings (a replay by another build warns): the commit this
# tree was configured at, "-dirty" with local changes. Reconfigure to refresh it.
execute_process(COMMAND git describe --always --dirty --abbrev=12
                WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                OUTPUT_VARIABLE CRANE_BUILD_ID OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE crane_git_rc ERROR_QUIET)
if(NOT crane_git_rc EQUAL 0 OR CRANE_BUILD_ID STREQUAL "")
    set(CRANE_BUILD_ID "unknown")
endif()
add_compile_definitions(CRANE_BUILD_ID="${CRANE_BUILD_ID}")

function(crane_target_warnings target)
    target_compile_options(${target} PRIVATE ${CRANE_WARNINGS})
endfunction()

enable_testing()

add_subdirectory(common)
add_subdirectory(assess)
add_subdirectory(record)
add_subdirectory(sim)
# The network modules: protocol (wire format), server, client.
foreach(mod protocol server client)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${mod}/CMakeLists.txt)
        add_subdirectory(${mod})
    endif()
endforeach()
foreach(lib common_core assess_core record_core protocol_core)
    if(TARGET ${lib})
        crane_fuzz_instrument(${lib})
    endif()
endforeach()
add_subdirectory(tests)
