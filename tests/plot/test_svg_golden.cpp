// Plots byte for byte as before: tests/plot/golden/*.svg were written from golden_inputs.hpp
// by the SVG writer of the build before the redesign (then engine/scenes/src/svg.cpp).
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "granular/plot/svg.hpp"
// After the writer: the inputs name its types.
#include "golden_inputs.hpp"

namespace {

std::string golden_file(const std::string& name) {
  std::ifstream f(std::string(PLOT_GOLDEN_DIR) + "/" + name);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace

TEST(SvgGolden, LinearPlotIsByteIdentical) {
  const auto want = golden_file("linear.svg");
  ASSERT_FALSE(want.empty());
  EXPECT_EQ(granular::plot::render_plot(golden::linear_plot()), want);
}

TEST(SvgGolden, LogLogPlotIsByteIdentical) {
  const auto want = golden_file("loglog.svg");
  ASSERT_FALSE(want.empty());
  EXPECT_EQ(granular::plot::render_plot(golden::loglog_plot()), want);
}

TEST(SvgGolden, SnapshotIsByteIdentical) {
  const auto want = golden_file("snapshot.svg");
  ASSERT_FALSE(want.empty());
  const auto s = golden::snapshot_input();
  EXPECT_EQ(granular::plot::render_snapshot({s.t, s.x, s.y, s.radius, s.grain}, "drum <composite> & walls"), want);
}
