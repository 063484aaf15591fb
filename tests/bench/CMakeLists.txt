# `granulard bench peers`' CPU pinning: its option checks, a CPU it cannot use (reported, run
# unpinned) and the default CPU, with granulard alone (no LAMMPS needed; ~10 s idle).
add_test(NAME bench_peers_pinning
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_peers_cli.sh $<TARGET_FILE:granulard>)
set_tests_properties(bench_peers_pinning PROPERTIES LABELS "bench;no_sanitize" TIMEOUT 300)
# `granulard bench stored`' option checks and refusals on a tiny drum's database (~5 s).
add_test(NAME bench_stored_cli
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_stored_cli.sh $<TARGET_FILE:granulard>)
set_tests_properties(bench_stored_cli PROPERTIES LABELS "bench" TIMEOUT 300)
