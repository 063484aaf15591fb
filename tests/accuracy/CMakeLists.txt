# Accuracy study tests: convergence rates on the smooth problems and the tolerance-driven
# dt on a collision the error model was not fitted on (label "physics"), and the
# `granulard bench accuracy --quick --json` smoke test (label "accuracy").
add_executable(accuracy_tests test_accuracy.cpp)
target_link_libraries(accuracy_tests PRIVATE granular::bench granular::engine granular::options GTest::gtest_main)
gtest_discover_tests(accuracy_tests PROPERTIES LABELS "physics" DISCOVERY_TIMEOUT 60)

# The quick study runs about a minute in Release; under ASan+UBSan it would not fit CI.
add_test(NAME accuracy_quick_smoke
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_quick.sh $<TARGET_FILE:granulard>)
set_tests_properties(accuracy_quick_smoke PROPERTIES LABELS "accuracy;no_sanitize" TIMEOUT 300)

add_test(NAME accuracy_pool_and_tolerance_option
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_pool.sh $<TARGET_FILE:granulard> ${PROJECT_SOURCE_DIR}/scripts/accuracy-pool)
set_tests_properties(accuracy_pool_and_tolerance_option PROPERTIES LABELS "accuracy" TIMEOUT 60)
