# Bit-exact series of small runs recorded before the redesign (tests/golden/series).
add_executable(golden_test test_golden.cpp)
target_link_libraries(golden_test PRIVATE granular::scenes granular::options GTest::gtest_main)
target_compile_definitions(golden_test PRIVATE GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/series")
gtest_discover_tests(golden_test PROPERTIES LABELS "golden")
