# Plotting tests: the SVG writer alone (granular::plot links no engine or scene target).
add_executable(plot_test test_svg.cpp test_svg_golden.cpp)
target_link_libraries(plot_test PRIVATE granular::plot granular::options GTest::gtest_main)
target_compile_definitions(plot_test PRIVATE PLOT_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden")
gtest_discover_tests(plot_test PROPERTIES LABELS "plot")
