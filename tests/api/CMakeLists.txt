# API unit tests: request parsing, hashing, problem documents, router (no server).
add_executable(api_test
  test_request.cpp
  test_fuzz_regressions.cpp
  test_execution.cpp
)
target_link_libraries(api_test PRIVATE granular::api granular::options GTest::gtest_main)
target_compile_definitions(api_test PRIVATE FUZZ_CORPUS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fuzz_regressions")
gtest_discover_tests(api_test PROPERTIES LABELS "api" DISCOVERY_TIMEOUT 60)

# The libFuzzer target (tests/api/fuzz_request.cpp) is built by scripts/fuzz with clang,
# outside this g++ build.
