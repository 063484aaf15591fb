# Scenes tests. analysis is pure; params/scenes link the engine (tiny drum and heap runs).
add_executable(scenes_analysis_test test_analysis.cpp)
target_link_libraries(scenes_analysis_test PRIVATE granular::scenes granular::options GTest::gtest_main)
gtest_discover_tests(scenes_analysis_test PROPERTIES LABELS "scenes")

add_executable(scenes_test test_params.cpp test_scenes.cpp test_estimate.cpp test_steady_state.cpp)
target_link_libraries(scenes_test PRIVATE granular::scenes granular::options GTest::gtest_main)
gtest_discover_tests(scenes_test PROPERTIES LABELS "scenes")

# The silo: its analysis and tiny runs (always), the Beverloo study (label "long") and its
# two-orifice check (always).
add_executable(scenes_silo_test test_silo.cpp)
target_link_libraries(scenes_silo_test PRIVATE granular::scenes granular::options GTest::gtest_main)
gtest_discover_tests(scenes_silo_test PROPERTIES LABELS "scenes")
add_executable(scenes_silo_long_test test_silo_beverloo.cpp)
target_link_libraries(scenes_silo_long_test PRIVATE granular::scenes granular::plot granular::options GTest::gtest_main)
gtest_discover_tests(scenes_silo_long_test PROPERTIES LABELS "long" TIMEOUT 14400 DISCOVERY_TIMEOUT 60)
# The two-orifice Beverloo check: ~13 s of CPU in Release, so minutes under the sanitizers
# at -O1 (not measured), where it would add nothing: scenes_silo_test's tiny runs take the
# same code paths there. Hence no_sanitize.
add_executable(scenes_silo_beverloo_test test_silo_beverloo_ci.cpp)
target_link_libraries(scenes_silo_beverloo_test PRIVATE granular::scenes granular::options GTest::gtest_main)
gtest_discover_tests(scenes_silo_beverloo_test PROPERTIES LABELS "scenes;no_sanitize" TIMEOUT 300)
