# A real single-node Slurm cluster started by the test itself (root; slurm-wlm and munge from
# scripts/setup). Label "slurm": `ctest -L slurm`; not under the sanitizers (the jobs' workers
# would run the sanitized binary under Slurm's process tracking). Exit 77 (not root) counts as skipped.
add_test(NAME slurm.smoke COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/smoke.sh 26817)
set_tests_properties(slurm.smoke PROPERTIES LABELS "e2e;slurm;no_sanitize" TIMEOUT 120 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
# The Slurm executor against the local one (identical, kill, many, restart, cancel); ~90 s.
add_test(NAME slurm.executor COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/executor.sh $<TARGET_FILE:granulard> 26827)
set_tests_properties(slurm.executor PROPERTIES LABELS "e2e;slurm;no_sanitize" TIMEOUT 400 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
# reproduce --url through the Slurm executor: interrupted and rerun, no run submitted twice,
# the report identical to the in-process one (reproduce.sh; the local executor's case is
# studies.reproduce_url in tests/studies).
add_test(NAME slurm.reproduce COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/reproduce.sh slurm $<TARGET_FILE:granulard> 26837)
set_tests_properties(slurm.reproduce PROPERTIES LABELS "e2e;slurm;no_sanitize" TIMEOUT 300 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
