# End-to-end tests (label "e2e"): the shell clients and the README walk-through against the
# real daemon. They need bash, curl, jq, shellcheck, xmllint and sqlite3 (scripts/setup).
find_program(BASH_PROGRAM bash REQUIRED)

# Every client script and test script passes shellcheck (clients/.shellcheckrc lets it follow
# the sourced clients/lib.sh).
add_test(NAME e2e_shellcheck
  COMMAND ${BASH_PROGRAM} -c "shellcheck -- clients/* tests/e2e/*.sh tests/accuracy/*.sh tests/slurm/*.sh scripts/study-partials scripts/estimate-check scripts/forks-pool scripts/accuracy-pool"
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# The clients without a daemon: --help, bad command lines (2), unreachable daemon (4).
add_test(NAME e2e_clients_offline
  COMMAND ${BASH_PROGRAM} ${CMAKE_CURRENT_SOURCE_DIR}/clients_offline.sh ${PROJECT_SOURCE_DIR})

# The README walk-through, run as written against granulard on a free loopback port with a
# temporary database, then a restart of the daemon on that database.
add_test(NAME e2e_readme_walkthrough
  COMMAND ${BASH_PROGRAM} ${CMAKE_CURRENT_SOURCE_DIR}/readme_walkthrough.sh
          $<TARGET_FILE:granulard> ${PROJECT_SOURCE_DIR})

# reproduce's command line: an option that would be ignored is refused (2), naming it.
add_test(NAME e2e_reproduce_cli
  COMMAND ${BASH_PROGRAM} -c "out=$(\"$0\" reproduce --preset smoke --url http://127.0.0.1:9 --checkpoint-minutes 1 --out \"$1\" 2>&1); s=$?; echo \"$out\"; [ $s -eq 2 ] && grep -q -- '--checkpoint-minutes is for local runs' <<< \"$out\""
          $<TARGET_FILE:granulard> ${CMAKE_CURRENT_BINARY_DIR}/reproduce_cli_out)

set_tests_properties(e2e_shellcheck e2e_clients_offline e2e_reproduce_cli PROPERTIES LABELS e2e TIMEOUT 60)
set_tests_properties(e2e_readme_walkthrough PROPERTIES LABELS e2e TIMEOUT 90)
