# Engine tests: physics against analytic results (label "physics"); slow validations "long".
add_executable(engine_tests
  test_integrator.cpp
  test_collision.cpp
  test_neighbor.cpp
  test_grains.cpp
  test_energy.cpp
  test_hard_cases.cpp
  test_checkpoint.cpp
  test_friction_history.cpp
  test_gravity.cpp
  test_checkpoint_fixture.cpp
  test_codec.cpp
  test_stability_region.cpp
  test_laws.cpp
  test_hertz.cpp
  test_literal_damping.cpp
  test_implicit.cpp
)
target_link_libraries(engine_tests PRIVATE granular::engine granular::options GTest::gtest_main)
# Checkpoints of an earlier engine, loaded by test_checkpoint_fixture.cpp.
target_compile_definitions(engine_tests PRIVATE GRANULAR_ENGINE_FIXTURES="${CMAKE_CURRENT_SOURCE_DIR}/fixtures")
gtest_discover_tests(engine_tests PROPERTIES LABELS "physics" DISCOVERY_TIMEOUT 60)

# 1e6 steps of the real engine per case (~4 s each): three cases here, in Release only (the
# sanitizers make it ~10x slower); all 35 in the long suite; the same check on the test
# equation for every case runs in engine_tests.
add_executable(engine_stability_tests
  test_stability_engine.cpp
)
target_link_libraries(engine_stability_tests PRIVATE granular::engine granular::options GTest::gtest_main)
# One CTest test (gtest_discover_tests flattens a list of labels).
add_test(NAME engine_stability_tests COMMAND engine_stability_tests)
set_tests_properties(engine_stability_tests PROPERTIES LABELS "physics;no_sanitize" TIMEOUT 600)

# Slow validations (run with ctest -L long): re-measure the stability table and the limits,
# every scheme and damping ratio on the real engine.
add_executable(engine_long_tests
  test_stability.cpp
  test_stability_table.cpp
  test_stability_engine.cpp
)
target_compile_definitions(engine_long_tests PRIVATE GRANULAR_STABILITY_ALL_CASES=1)
target_link_libraries(engine_long_tests PRIVATE granular::engine granular::options GTest::gtest_main)
gtest_discover_tests(engine_long_tests PROPERTIES LABELS "long" DISCOVERY_TIMEOUT 60)
