# A real single-node Slurm cluster started by the test itself (root; slurm-wlm and munge from
# scripts/setup). Label "slurm": `ctest -L slurm`; not under the sanitizers (it runs no code of this
# build yet). Exit 77 (not root) counts as skipped.
add_test(NAME slurm.smoke COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/smoke.sh 26817)
set_tests_properties(slurm.smoke PROPERTIES LABELS "e2e;slurm;no_sanitize" TIMEOUT 120 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
