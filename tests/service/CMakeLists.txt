# Service tests: a real daemon on an ephemeral loopback port with a real database file.
add_executable(service_test
  test_contract.cpp
  test_bad_requests.cpp
  test_streams.cpp
  test_restart.cpp
  test_limits.cpp
  test_http_gate.cpp
  test_connections.cpp
  test_volume_reads.cpp
  test_edge_cases.cpp
  test_store_faults.cpp
  test_frames.cpp
)
target_link_libraries(service_test PRIVATE granular::service granular::options SQLite::SQLite3 GTest::gtest_main)
# The restart test drives the real binary (SIGTERM, restart, resume).
target_compile_definitions(service_test PRIVATE GRANULARD_BIN="$<TARGET_FILE:granulard>")
add_dependencies(service_test granulard)
gtest_discover_tests(service_test PROPERTIES LABELS "service" TIMEOUT 240 DISCOVERY_TIMEOUT 60)
