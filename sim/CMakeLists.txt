# crane-sim: offline, headless runner of a scenario with a timed input script.
add_executable(crane-sim main.c output.c)
target_link_libraries(crane-sim PRIVATE common_core)
crane_target_warnings(crane-sim)
