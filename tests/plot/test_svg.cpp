// SVG output is well-formed XML whatever the input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "granular/plot/svg.hpp"

using namespace granular::plot;

namespace {
// Minimal XML well-formedness check: balanced tags, quoted attributes, and no raw '<' or
// stray '&' in text or attribute values (only the five predefined entities).
::testing::AssertionResult well_formed(const std::string& s) {
  std::vector<std::string> stack;
  std::size_t i = 0;
  if (s.rfind("<?xml", 0) == 0) i = s.find("?>") + 2;
  while (i < s.size()) {
    if (s[i] == '<') {
      const std::size_t end = s.find('>', i);
      if (end == std::string::npos) return ::testing::AssertionFailure() << "unterminated tag at " << i;
      std::string tag = s.substr(i + 1, end - i - 1);
      // Quotes must pair up inside the tag and contain no '<'.
      std::size_t q = 0;
      for (char c : tag) q += c == '"';
      if (q % 2) return ::testing::AssertionFailure() << "unbalanced quotes in <" << tag << ">";
      if (tag.find('<') != std::string::npos) return ::testing::AssertionFailure() << "'<' inside a tag";
      if (tag.front() == '/') {
        const std::string name = tag.substr(1);
        if (stack.empty() || stack.back() != name)
          return ::testing::AssertionFailure() << "closing </" << name << "> does not match";
        stack.pop_back();
      } else if (tag.back() != '/') {
        stack.push_back(tag.substr(0, tag.find_first_of(" \n\t")));
      }
      i = end + 1;
    } else if (s[i] == '&') {
      bool ok = false;
      for (const char* e : {"&amp;", "&lt;", "&gt;", "&quot;", "&apos;"})
        ok = ok || s.compare(i, std::char_traits<char>::length(e), e) == 0;
      if (!ok) return ::testing::AssertionFailure() << "stray '&' at " << i;
      ++i;
    } else if (s[i] == '>') {
      return ::testing::AssertionFailure() << "stray '>' at " << i;
    } else {
      ++i;
    }
  }
  if (!stack.empty()) return ::testing::AssertionFailure() << "unclosed <" << stack.back() << ">";
  return ::testing::AssertionSuccess();
}
}  // namespace

TEST(Svg, PlotIsWellFormedWithHostileText) {
  PlotSpec p;
  p.title = "a <b> & \"c\" 'd' \x01";
  p.x_label = "t (T) <&>";
  p.y_label = "Theta (deg)";
  Series s{"series <1> & co", {0, 1, 2, 3}, {1, std::nan(""), 3, 4}, {0.1, 0.2, 0.3, 0.4}, true};
  p.series.push_back(s);
  p.series.push_back({"line", {0, 1, 2}, {3, 2, 1}, {}, false});
  const auto svg = render_plot(p);
  EXPECT_TRUE(well_formed(svg));
  EXPECT_NE(svg.find("a &lt;b&gt; &amp; &quot;c&quot;"), std::string::npos);
  EXPECT_EQ(svg.find("nan"), std::string::npos);
  EXPECT_NE(svg.find("<circle"), std::string::npos);  // markers drawn
}

TEST(Svg, LogAxesSkipNonPositiveValues) {
  PlotSpec p;
  p.log_x = p.log_y = true;
  p.title = "log";
  p.series.push_back({"h", {0, 1, 10, 100}, {-1, 1, 0.1, 0.01}, {}, true});
  const auto svg = render_plot(p);
  EXPECT_TRUE(well_formed(svg));
  EXPECT_EQ(svg.find("inf"), std::string::npos);
  // 3 valid points -> 3 markers (plus one legend marker).
  std::size_t n = 0;
  for (std::size_t at = svg.find("<circle"); at != std::string::npos; at = svg.find("<circle", at + 1)) ++n;
  EXPECT_EQ(n, 4u);
}

TEST(Svg, EmptyPlotIsWellFormed) {
  EXPECT_TRUE(well_formed(render_plot(PlotSpec{})));
}

TEST(Svg, SnapshotDrawsEveryDisk) {
  const std::vector<double> x = {0, 1, 2, 5};
  const std::vector<double> y = {0, 0, 1, std::numeric_limits<double>::infinity()};
  const std::vector<double> radius = {0.5, 0.5, 0.5, 0.5};
  const std::vector<std::int64_t> grain = {-1, 0, 0, 1};
  const auto svg = render_snapshot({0.0, x, y, radius, grain}, "drum <seed 1>");
  EXPECT_TRUE(well_formed(svg));
  std::size_t n = 0;
  for (std::size_t at = svg.find("<circle"); at != std::string::npos; at = svg.find("<circle", at + 1)) ++n;
  EXPECT_EQ(n, 3u);  // the non-finite disk is skipped
}
