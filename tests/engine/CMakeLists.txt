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
)
target_link_libraries(engine_tests PRIVATE granular::engine granular::options GTest::gtest_main)
# Checkpoints of an earlier engine, loaded by test_checkpoint_fixture.cpp.
target_compile_definitions(engine_tests PRIVATE GRANULAR_ENGINE_FIXTURES="${CMAKE_CURRENT_SOURCE_DIR}/fixtures")
gtest_discover_tests(engine_tests PROPERTIES LABELS "physics" DISCOVERY_TIMEOUT 60)

# Slow validation: re-measure the stability table (run with ctest -L long).
add_executable(engine_long_tests
  test_stability.cpp
)
target_link_libraries(engine_long_tests PRIVATE granular::engine granular::options GTest::gtest_main)
gtest_discover_tests(engine_long_tests PROPERTIES LABELS "long" DISCOVERY_TIMEOUT 60)
