# crane-sim: offline, headless runner of a scenario with a timed input script, and the
# offline re-simulation of recordings (--record, --replay). protocol_core gives the event
# names of the server's events that recordings hold.
add_executable(crane-sim main.c output.c replay.c)
target_link_libraries(crane-sim PRIVATE record_core protocol_core common_core)
crane_target_warnings(crane-sim)
