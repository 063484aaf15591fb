// SVG output is well-formed XML whatever the input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <utility>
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
  // An empty frame says that it has no data (a report's part not run drew a blank frame
  // with a legend), and a plot with data does not.
  PlotSpec p;
  p.series.push_back({"not run", {}, {}, {}, true});
  EXPECT_NE(render_plot(p).find(">no data</text>"), std::string::npos);
  p.series.push_back({"run", {1}, {2}, {}, true});
  EXPECT_EQ(render_plot(p).find(">no data</text>"), std::string::npos);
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

namespace {
/// The x and y attributes of the legend's box (the only rect with a fill-opacity).
std::pair<double, double> legend_corner(const std::string& svg) {
  const std::size_t at = svg.rfind("<rect x=\"");
  EXPECT_NE(at, std::string::npos);
  const std::string tag = svg.substr(at, svg.find('>', at) - at);
  EXPECT_NE(tag.find("fill-opacity"), std::string::npos);
  auto attr = [&](const char* name) {
    const std::size_t p = tag.find(std::string(" ") + name + "=\"") + std::char_traits<char>::length(name) + 3;
    return std::stod(tag.substr(p));
  };
  return {attr("x"), attr("y")};
}
}  // namespace

TEST(Svg, LegendAvoidsTheData) {
  // A rising line fills the top-right and bottom-left corners; the legend must go to one
  // of the free ones (top left: the first free corner in the writer's order).
  PlotSpec p;
  p.series.push_back({"rising", {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10}, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10}, {}, false});
  const auto [x, y] = legend_corner(render_plot(p));
  EXPECT_LT(x, p.width / 2.0);
  EXPECT_LT(y, p.height / 2.0);
  // A falling line leaves top right free: the default corner.
  PlotSpec q;
  q.series.push_back({"falling", {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10}, {10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0}, {}, false});
  const auto [qx, qy] = legend_corner(render_plot(q));
  EXPECT_GT(qx, q.width / 2.0);
  EXPECT_LT(qy, q.height / 2.0);
}

TEST(Svg, LegendFitsItsLongestLabel) {
  // 7 px per character at 12 px sans-serif bounds its drawn width from above for ASCII;
  // the box must stay inside the plot whatever the label length.
  PlotSpec p;
  p.series.push_back({std::string(120, 'w'), {0, 1}, {1, 0}, {}, false});
  const auto svg = render_plot(p);
  const auto [x, y] = legend_corner(svg);
  EXPECT_GE(x, 78.0);  // the left margin: the box starts inside the plot area
  EXPECT_TRUE(well_formed(svg));
}

TEST(Svg, LongLabelsWrapInsideTheFrame) {
  // Fig. 6's legend ran past the frame: labels of about 80 characters in a plot 660 px wide.
  // Wrapped at spaces, every legend line ends inside the plot (7 px per character bounds
  // the drawn width of ASCII text from above), and no word is lost.
  PlotSpec p;
  std::string label;
  for (int i = 0; i < 30; ++i) label += (i ? " " : "") + std::string("word") + std::to_string(i);
  p.series.push_back({label, {0, 1}, {1, 0}, {}, false});
  p.series.push_back({"short", {0, 1}, {0, 1}, {}, true});
  const auto svg = render_plot(p);
  EXPECT_TRUE(well_formed(svg));
  const std::size_t legend = svg.rfind("<rect x=\"");
  std::string joined;
  int lines = 0;
  for (std::size_t at = svg.find("<text x=\"", legend); at != std::string::npos; at = svg.find("<text x=\"", at + 1)) {
    const double x = std::stod(svg.substr(at + 9));
    const std::size_t b = svg.find('>', at) + 1, e = svg.find("</text>", b);
    const std::string text = svg.substr(b, e - b);
    EXPECT_LE(x + 7.0 * static_cast<double>(text.size()), p.width - 10.0) << text;
    if (text != "short") joined += (joined.empty() ? "" : " ") + text;
    ++lines;
  }
  EXPECT_GE(lines, 4);  // 30 words of 5-6 characters do not fit on one line of ~80
  EXPECT_EQ(joined, label);
}

TEST(Svg, LegendMakesRoomWhenEveryCornerHoldsData) {
  // Fig. 3 and fig. 6 had data in all four corners, and the legend hid a point. The plot
  // then leaves room above the data: no data marker (drawn before the legend) lies in
  // the legend's box.
  PlotSpec p;
  p.series.push_back({"four corners", {0, 0, 5, 10, 10}, {0, 10, 5, 0, 10}, {}, true});
  p.series.push_back({"a second series with a longer label", {1, 9}, {9, 1}, {}, true});
  const auto svg = render_plot(p);
  EXPECT_TRUE(well_formed(svg));
  const auto [bx, by] = legend_corner(svg);
  const std::size_t legend = svg.rfind("<rect x=\"");
  const std::string rect = svg.substr(legend, svg.find('>', legend) - legend);
  const double bw = std::stod(rect.substr(rect.find(" width=\"") + 8)), bh = std::stod(rect.substr(rect.find(" height=\"") + 9));
  int markers = 0;
  for (std::size_t at = svg.find("<circle cx=\""); at != std::string::npos && at < legend; at = svg.find("<circle cx=\"", at + 1)) {
    const double cx = std::stod(svg.substr(at + 12));
    const double cy = std::stod(svg.substr(svg.find("cy=\"", at) + 4));
    EXPECT_FALSE(cx >= bx && cx <= bx + bw && cy >= by && cy <= by + bh) << "marker at " << cx << ", " << cy;
    ++markers;
  }
  EXPECT_EQ(markers, 7);
}

namespace {
/// The legend box (x, y, width, height): the last rect, the only one with a fill-opacity.
std::vector<double> legend_box(const std::string& svg) {
  const std::size_t at = svg.rfind("<rect x=\"");
  const std::string rect = svg.substr(at, svg.find('>', at) - at);
  auto attr = [&](const char* name) { return std::stod(rect.substr(rect.find(std::string(" ") + name + "=\"") + std::strlen(name) + 3)); };
  return {attr("x"), attr("y"), attr("width"), attr("height")};
}
/// The centres of the data markers (circles drawn before the legend box).
std::vector<std::pair<double, double>> marker_centres(const std::string& svg) {
  std::vector<std::pair<double, double>> c;
  const std::size_t legend = svg.rfind("<rect x=\"");
  for (std::size_t at = svg.find("<circle cx=\""); at != std::string::npos && at < legend; at = svg.find("<circle cx=\"", at + 1))
    c.emplace_back(std::stod(svg.substr(at + 12)), std::stod(svg.substr(svg.find("cy=\"", at) + 4)));
  return c;
}
}  // namespace

TEST(Svg, LegendHidesNoMarkerWhenOneCornerIsCrowded) {
  // Markers crowd the top right (a 10 x 10 grid over its quarter) and one sits in each other
  // corner, and the legend has 16 entries (264 px of a 344 px frame): every corner hides a
  // point, and room above the data (the writer's old way, at most 60 % of the height) hid
  // some of the crowd. The legend now goes outside the frame: no marker's centre in its box.
  PlotSpec p;
  Series crowd{"crowd", {}, {}, {}, true};
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) crowd.x.push_back(5.0 + 0.5 * i), crowd.y.push_back(5.0 + 0.5 * j);
  p.series.push_back(crowd);
  p.series.push_back({"corners", {0, 0, 10}, {0, 10, 0}, {}, true});
  for (int k = 0; k < 14; ++k) p.series.push_back({"entry " + std::to_string(k), {}, {}, {}, false});
  const auto svg = render_plot(p);
  EXPECT_TRUE(well_formed(svg));
  const auto b = legend_box(svg);
  const auto centres = marker_centres(svg);
  EXPECT_EQ(centres.size(), 103u);
  for (const auto& [cx, cy] : centres)
    EXPECT_FALSE(cx >= b[0] && cx <= b[0] + b[2] && cy >= b[1] && cy <= b[1] + b[3]) << "marker at " << cx << ", " << cy;
  // Outside the frame and inside the document.
  EXPECT_GE(b[0] + b[2], 0.0);
  EXPECT_LE(b[0] + b[2], p.width);
  EXPECT_LE(b[1] + b[3], p.height);
}

TEST(Svg, LegendKeepsClearOfMarkersOnItsEdge) {
  // Fig. 3 of the standard study: three points at the highest Omega, 4 px left of the
  // top-right box, were half hidden (their centres just outside it) while the top left was
  // free. A marker's half-size (4.5 px) around the box counts: the legend takes the top left.
  PlotSpec p{"Theta(Omega)", "Omega (1/T)", "Theta (deg)", {}, true, false, 760, 460};
  const std::vector<double> om = {0.0036, 0.0072, 0.0144, 0.0288, 0.0577, 0.1154};
  const double th[3][6] = {{27.64, 27.11, 28.63, 28.97, 31.36, 34.46},
                           {26.03, 27.33, 28.49, 29.81, 31.70, 36.52},
                           {27.87, 28.58, 29.06, 30.00, 30.76, 36.28}};
  const char* names[] = {"composite", "spheres, Haff-Werner", "spheres, Cundall-Strack"};
  for (int k = 0; k < 3; ++k) {
    p.series.push_back({names[k], om, std::vector<double>(th[k], th[k] + 6), {}, true});
    p.series.push_back({"fit: m not determined", {}, {}, {}, false});
  }
  const auto svg = render_plot(p);
  const auto b = legend_box(svg);
  for (const auto& [cx, cy] : marker_centres(svg))
    EXPECT_FALSE(cx >= b[0] - 4.5 && cx <= b[0] + b[2] + 4.5 && cy >= b[1] - 4.5 && cy <= b[1] + b[3] + 4.5)
        << "marker at " << cx << ", " << cy;
  EXPECT_LT(b[0], p.width / 2.0);
}

TEST(Svg, SeriesCanShareAColour) {
  PlotSpec p;
  p.series.push_back({"points", {0, 1}, {0, 1}, {}, true});
  Series fit{"", {0, 1}, {0, 1}, {}, false};
  fit.colour = 0;
  fit.dashed = true;
  p.series.push_back(fit);
  const auto svg = render_plot(p);
  const std::size_t line = svg.find("<polyline");
  ASSERT_NE(line, std::string::npos);
  const std::string tag = svg.substr(line, svg.find('>', line) - line);
  EXPECT_NE(tag.find("#1f77b4"), std::string::npos);  // palette entry 0, not entry 1
  EXPECT_NE(tag.find("stroke-dasharray"), std::string::npos);
}

namespace {
std::size_t count_of(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}
}  // namespace

// Marker shapes and joined markers (the Xi map: one line per series through its points,
// marker per law). Each shape is drawn once per valid point plus once in the legend; a
// joined series draws its line and its legend sample carries both line and marker.
TEST(Svg, MarkerShapesAndJoinedSeries) {
  PlotSpec p;
  Series sq{"squares", {1, 2, 3}, {1, 4, 2}, {}, true};
  sq.shape = Marker::square, sq.joined = true;
  Series tri{"triangles", {1, 2}, {3, 3}, {0.5, 0.5}, true};
  tri.shape = Marker::triangle;
  Series dia{"diamonds", {1.5, std::nan("")}, {2, 2}, {}, true};
  dia.shape = Marker::diamond;
  p.series = {sq, tri, dia};
  const auto svg = render_plot(p);
  EXPECT_TRUE(well_formed(svg));
  EXPECT_EQ(count_of(svg, "<circle"), 0u);                 // no default circles for these shapes
  EXPECT_EQ(count_of(svg, "width=\"6.4\""), 3u + 1u);      // 3 squares + legend
  EXPECT_EQ(count_of(svg, "<polygon"), 2u + 1u + 1u + 1u);  // 2 triangles, 1 valid diamond, their legends
  EXPECT_EQ(count_of(svg, "<polyline"), 1u);               // only the joined series has a line
  // Legend: a line sample for the joined series only (the frame rect and legend box are rects, not lines).
  const std::size_t legend = svg.rfind("fill-opacity");
  ASSERT_NE(legend, std::string::npos);
  EXPECT_EQ(count_of(svg.substr(legend), "<line"), 1u);
}
