// Minimal SVG writer: every document is built from escaped text and finite numbers only,
// so the output is always well-formed XML whatever the input (NaN points are skipped).
#include "granular/plot/svg.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <string_view>
#include <tuple>
#include <utility>

namespace granular::plot {
namespace {

std::string esc(std::string_view s) {
  std::string o;
  o.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&apos;"; break;
      default:
        // Control characters other than tab/newline are not allowed in XML 1.0.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n') o += ' ';
        else o += c;
    }
  }
  return o;
}

std::string num(double v) {
  if (!std::isfinite(v)) v = 0.0;
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

std::string tick_label(double v) {
  char b[32];
  if (v != 0.0 && (std::fabs(v) >= 1e5 || std::fabs(v) < 1e-3)) std::snprintf(b, sizeof b, "%.0e", v);
  else std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

constexpr const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                    "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};

const char* colour_of(const Series& s, std::size_t position) {
  const std::size_t k = s.colour >= 0 ? static_cast<std::size_t>(s.colour) : position;
  return kColours[k % std::size(kColours)];
}

const char* dash(const Series& s) {
  return s.dashed ? " stroke-dasharray=\"6,4\"" : s.dotted ? " stroke-dasharray=\"1.5,3\"" : "";
}

bool draws_line(const Series& s) { return !s.markers || s.joined; }

/// One open marker of radius 3.5 px (a square or triangle of the same visual size).
void marker(std::ostringstream& o, Marker shape, double X, double Y, const char* colour) {
  const std::string style = std::string("\" fill=\"none\" stroke=\"") + colour + "\" stroke-width=\"1.5\"/>\n";
  switch (shape) {
    case Marker::circle:
      o << "<circle cx=\"" << num(X) << "\" cy=\"" << num(Y) << "\" r=\"3.5" << style;
      break;
    case Marker::square:
      o << "<rect x=\"" << num(X - 3.2) << "\" y=\"" << num(Y - 3.2) << "\" width=\"6.4\" height=\"6.4" << style;
      break;
    case Marker::triangle:
      o << "<polygon points=\"" << num(X) << ',' << num(Y - 4.5) << ' ' << num(X - 4) << ',' << num(Y + 3) << ' '
        << num(X + 4) << ',' << num(Y + 3) << style;
      break;
    case Marker::diamond:
      o << "<polygon points=\"" << num(X) << ',' << num(Y - 4.5) << ' ' << num(X - 4.5) << ',' << num(Y) << ' ' << num(X)
        << ',' << num(Y + 4.5) << ' ' << num(X + 4.5) << ',' << num(Y) << style;
      break;
  }
}

/// Characters as drawn: UTF-8 continuation bytes do not count (e.g. "±", "Θ").
std::size_t display_width(std::string_view s) {
  return static_cast<std::size_t>(std::count_if(s.begin(), s.end(), [](char c) {
    return (static_cast<unsigned char>(c) & 0xC0) != 0x80;
  }));
}

/// `label` cut at spaces into lines of at most max_chars characters; a longer word is cut.
std::vector<std::string> wrap_label(std::string_view label, std::size_t max_chars) {
  std::vector<std::string> out;
  std::string line;
  std::size_t at = 0;
  while (at < label.size()) {
    const std::size_t sp = label.find(' ', at);
    std::string_view word = label.substr(at, sp == std::string_view::npos ? std::string_view::npos : sp - at);
    at = sp == std::string_view::npos ? label.size() : sp + 1;
    while (display_width(word) > max_chars) {  // a word longer than a line: cut it (bytes; ASCII labels)
      if (!line.empty()) out.push_back(line), line.clear();
      out.emplace_back(word.substr(0, max_chars));
      word.remove_prefix(max_chars);
    }
    if (word.empty()) continue;
    if (!line.empty() && display_width(line) + 1 + display_width(word) > max_chars) out.push_back(line), line.clear();
    if (!line.empty()) line += ' ';
    line += word;
  }
  if (!line.empty()) out.push_back(line);
  return out;
}

struct Axis {
  bool log = false;
  double lo = 0, hi = 1;
  double to(double v) const { return log ? std::log10(v) : v; }
  bool valid(double v) const { return std::isfinite(v) && (!log || v > 0); }
};

void fit_range(Axis& a, double lo, double hi) {
  if (!(lo <= hi)) lo = a.log ? 1 : 0, hi = a.log ? 10 : 1;
  if (a.log) {
    // Whole decades, but never with data on the frame: a curve at exactly 10^k would
    // hide under it.
    lo = std::min(std::floor(std::log10(lo)), std::log10(lo) - 0.1);
    hi = std::max(std::ceil(std::log10(hi)), std::log10(hi) + 0.1);
    if (hi <= lo) hi = lo + 1;
  } else {
    if (hi == lo) {
      const double d = lo == 0 ? 1.0 : std::fabs(lo) * 0.1;
      lo -= d, hi += d;
    }
    const double pad = 0.05 * (hi - lo);
    lo -= pad, hi += pad;
  }
  a.lo = lo, a.hi = hi;
}

std::vector<double> ticks(const Axis& a) {
  std::vector<double> t;
  if (a.log) {
    for (double e = std::ceil(a.lo); e <= a.hi + 1e-9; e += 1.0) t.push_back(e);
    return t;
  }
  const double raw = (a.hi - a.lo) / 6.0;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double f : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (f * mag >= raw) {
      step = f * mag;
      break;
    }
  for (double v = std::ceil(a.lo / step) * step; v <= a.hi + 1e-9 * step; v += step)
    t.push_back(std::fabs(v) < 1e-12 * step ? 0.0 : v);
  return t;
}

}  // namespace

namespace {

struct Rendered {
  std::string svg;
  std::size_t hidden = 0;  ///< drawn points, bar and line samples under the legend (with its margin)
  bool fits = true;        ///< beside the frame: the legend is no taller than the document
};

/// Where the legend goes: in one of the frame's corners, or outside it, right of or below
/// a frame shrunk to make room.
enum class Place { corner, right, below };

/// The legend's labels wrapped into lines of at most max_chars characters, and its box size.
struct LegendLayout {
  std::vector<std::vector<std::string>> lines;  ///< per series (empty for an unlabelled one)
  double width = 0, height = 0;                 ///< of the box (px); 0 when nothing is labelled
};

LegendLayout legend_layout(const PlotSpec& spec, double max_width) {
  LegendLayout l;
  const auto max_chars = static_cast<std::size_t>(std::max(8.0, (max_width - 36) / 7.0));
  l.lines.resize(spec.series.size());
  std::size_t longest = 0, line_count = 0;
  for (std::size_t k = 0; k < spec.series.size(); ++k) {
    if (spec.series[k].label.empty()) continue;
    l.lines[k] = wrap_label(spec.series[k].label, max_chars);
    for (const auto& line : l.lines[k]) longest = std::max(longest, display_width(line)), ++line_count;
  }
  if (line_count > 0) {
    l.width = std::min(36 + 7.0 * static_cast<double>(longest), max_width);
    l.height = 16.0 * static_cast<double>(line_count) + 8;
  }
  return l;
}

/// The plot with its legend at `place`: in a corner, the one whose box (with a margin of a
/// marker's size) covers the fewest drawn points, error-bar and line samples (the first
/// free one of top right, top left, bottom right, bottom left); outside, beside or under a
/// frame made smaller by the legend's size (the document grows only when the frame would
/// keep less than half its height; beside it, `fits` says whether the legend fits the height).
Rendered render_with(const PlotSpec& spec, Place place) {
  Rendered out;
  const double W = std::max(200, spec.width);
  double H = std::max(150, spec.height);
  const double ml = 78, mr = 20, mt = 40, mb = 56, inset = 6, gap = 10;
  double pw = W - ml - mr, ph = H - mt - mb;
  LegendLayout legend;
  double lx0 = 0, ly0 = 0;  // the legend box's corner when outside the frame
  if (place == Place::corner) {
    legend = legend_layout(spec, pw - 2 * inset);
  } else if (place == Place::right) {
    legend = legend_layout(spec, 0.4 * pw);
    pw -= legend.width + gap;
    lx0 = ml + pw + gap, ly0 = mt;
    out.fits = mt + legend.height + inset <= H;
  } else {
    legend = legend_layout(spec, pw);
    const double keep = std::max(ph - legend.height - gap, 0.5 * ph);
    H += keep - (ph - legend.height - gap);
    ph = keep;
    lx0 = ml, ly0 = mt + ph + mb;
  }
  const double x_label_y = mt + ph + mb - 14;
  Axis ax{spec.log_x}, ay{spec.log_y};
  double xlo = std::numeric_limits<double>::infinity(), xhi = -xlo, ylo = xlo, yhi = -xlo;
  for (const auto& s : spec.series)
    for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!ax.valid(s.x[i]) || !ay.valid(s.y[i])) continue;
      const double e = i < s.y_err.size() && std::isfinite(s.y_err[i]) ? std::fabs(s.y_err[i]) : 0.0;
      xlo = std::min(xlo, s.x[i]), xhi = std::max(xhi, s.x[i]);
      const double y0 = ay.valid(s.y[i] - e) ? s.y[i] - e : s.y[i];
      ylo = std::min(ylo, y0), yhi = std::max(yhi, s.y[i] + e);
    }
  const bool no_data = !(xlo <= xhi);
  fit_range(ax, xlo, xhi);
  fit_range(ay, ylo, yhi);
  auto px = [&](double v) { return ml + (ax.to(v) - ax.lo) / (ax.hi - ax.lo) * pw; };
  auto py = [&](double v) { return mt + ph - (ay.to(v) - ay.lo) / (ay.hi - ay.lo) * ph; };
  std::ostringstream o;
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << num(W) << "\" height=\"" << num(H)
    << "\" viewBox=\"0 0 " << num(W) << ' ' << num(H) << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << num(W / 2) << "\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">" << esc(spec.title)
    << "</text>\n";
  o << "<rect x=\"" << num(ml) << "\" y=\"" << num(mt) << "\" width=\"" << num(pw) << "\" height=\"" << num(ph)
    << "\" fill=\"none\" stroke=\"black\"/>\n";
  // Ticks, grid and tick labels; log axes label 10^k.
  for (double t : ticks(ax)) {
    const double v = ax.log ? std::pow(10.0, t) : t;
    const double X = px(v);
    o << "<line x1=\"" << num(X) << "\" y1=\"" << num(mt) << "\" x2=\"" << num(X) << "\" y2=\"" << num(mt + ph)
      << "\" stroke=\"#e0e0e0\"/>\n<line x1=\"" << num(X) << "\" y1=\"" << num(mt + ph) << "\" x2=\"" << num(X)
      << "\" y2=\"" << num(mt + ph + 5) << "\" stroke=\"black\"/>\n<text x=\"" << num(X) << "\" y=\""
      << num(mt + ph + 18) << "\" text-anchor=\"middle\">" << esc(tick_label(v)) << "</text>\n";
  }
  for (double t : ticks(ay)) {
    const double v = ay.log ? std::pow(10.0, t) : t;
    const double Y = py(v);
    o << "<line x1=\"" << num(ml) << "\" y1=\"" << num(Y) << "\" x2=\"" << num(ml + pw) << "\" y2=\"" << num(Y)
      << "\" stroke=\"#e0e0e0\"/>\n<line x1=\"" << num(ml - 5) << "\" y1=\"" << num(Y) << "\" x2=\"" << num(ml)
      << "\" y2=\"" << num(Y) << "\" stroke=\"black\"/>\n<text x=\"" << num(ml - 8) << "\" y=\"" << num(Y + 4)
      << "\" text-anchor=\"end\">" << esc(tick_label(v)) << "</text>\n";
  }
  o << "<text x=\"" << num(ml + pw / 2) << "\" y=\"" << num(x_label_y) << "\" text-anchor=\"middle\">"
    << esc(spec.x_label) << "</text>\n";
  o << "<text transform=\"translate(18," << num(mt + ph / 2) << ") rotate(-90)\" text-anchor=\"middle\">"
    << esc(spec.y_label) << "</text>\n";
  o << "<svg x=\"" << num(ml) << "\" y=\"" << num(mt) << "\" width=\"" << num(pw) << "\" height=\"" << num(ph)
    << "\" viewBox=\"" << num(ml) << ' ' << num(mt) << ' ' << num(pw) << ' ' << num(ph) << "\" overflow=\"hidden\">\n";
  for (std::size_t k = 0; k < spec.series.size(); ++k) {
    const auto& s = spec.series[k];
    const char* colour = colour_of(s, k);
    const std::size_t n = std::min(s.x.size(), s.y.size());
    if (draws_line(s)) {
      std::string pts;
      auto flush = [&] {
        if (!pts.empty())
          o << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"1.5\"" << dash(s) << " points=\""
            << pts << "\"/>\n";
        pts.clear();
      };
      for (std::size_t i = 0; i < n; ++i) {
        if (!ax.valid(s.x[i]) || !ay.valid(s.y[i])) {
          flush();
          continue;
        }
        pts += num(px(s.x[i])) + "," + num(py(s.y[i])) + " ";
      }
      flush();
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (!ax.valid(s.x[i]) || !ay.valid(s.y[i])) continue;
      const double X = px(s.x[i]), Y = py(s.y[i]);
      if (i < s.y_err.size() && std::isfinite(s.y_err[i]) && s.y_err[i] != 0.0) {
        const double e = std::fabs(s.y_err[i]);
        const double lo = ay.valid(s.y[i] - e) ? py(s.y[i] - e) : mt + ph;
        const double hi = py(s.y[i] + e);
        o << "<line x1=\"" << num(X) << "\" y1=\"" << num(lo) << "\" x2=\"" << num(X) << "\" y2=\"" << num(hi)
          << "\" stroke=\"" << colour << "\"/>\n<line x1=\"" << num(X - 3) << "\" y1=\"" << num(lo) << "\" x2=\""
          << num(X + 3) << "\" y2=\"" << num(lo) << "\" stroke=\"" << colour << "\"/>\n<line x1=\"" << num(X - 3)
          << "\" y1=\"" << num(hi) << "\" x2=\"" << num(X + 3) << "\" y2=\"" << num(hi) << "\" stroke=\"" << colour
          << "\"/>\n";
      }
      if (s.markers) marker(o, s.shape, X, Y, colour);
    }
  }
  o << "</svg>\n";
  if (no_data)  // an empty frame is not a result: say so (e.g. a part that was not run)
    o << "<text x=\"" << num(ml + pw / 2) << "\" y=\"" << num(mt + ph / 2) << "\" text-anchor=\"middle\" fill=\"#808080\">no data</text>\n";
  if (legend.height > 0) {
    const double lw = legend.width, lh = legend.height;
    auto hidden = [&](double bx, double by) {
      std::size_t count = 0;
      // A marker's half-size (4.5 px) around the box: a point on its edge is half hidden.
      constexpr double margin = 5.0;
      auto inside = [&](double X, double Y) {
        return X >= bx - margin && X <= bx + lw + margin && Y >= by - margin && Y <= by + lh + margin;
      };
      for (const auto& s : spec.series) {
        const std::size_t n = std::min(s.x.size(), s.y.size());
        bool have_prev = false;
        double X0 = 0, Y0 = 0;
        for (std::size_t i = 0; i < n; ++i) {
          if (!ax.valid(s.x[i]) || !ay.valid(s.y[i])) {
            have_prev = false;
            continue;
          }
          const double X = px(s.x[i]), Y = py(s.y[i]);
          count += inside(X, Y);
          if (i < s.y_err.size() && std::isfinite(s.y_err[i]) && s.y_err[i] != 0.0) {
            // Error bars hide it as well: sample the bar's drawn extent.
            const double e = std::fabs(s.y_err[i]);
            const double lo = ay.valid(s.y[i] - e) ? py(s.y[i] - e) : mt + ph, hi = py(s.y[i] + e);
            const int steps = std::min(64, static_cast<int>((lo - hi) / 4.0));
            for (int k = 1; k < steps; ++k) count += inside(X, hi + (lo - hi) * k / steps);
          }
          // A line hides the legend along its segments too: sample them every few pixels.
          if (draws_line(s) && have_prev) {
            const int steps = std::min(64, static_cast<int>(std::hypot(X - X0, Y - Y0) / 4.0));
            for (int k = 1; k < steps; ++k) {
              const double f = static_cast<double>(k) / steps;
              count += inside(X0 + f * (X - X0), Y0 + f * (Y - Y0));
            }
          }
          X0 = X, Y0 = Y, have_prev = true;
        }
      }
      return count;
    };
    double bx = lx0, by = ly0;
    if (place == Place::corner) {
      const std::pair<double, double> corners[] = {{ml + pw - inset - lw, mt + inset},
                                                   {ml + inset, mt + inset},
                                                   {ml + pw - inset - lw, mt + ph - inset - lh},
                                                   {ml + inset, mt + ph - inset - lh}};
      std::tie(bx, by) = corners[0];
      std::size_t best = hidden(bx, by);
      for (const auto& [cx, cy] : corners) {
        if (best == 0) break;
        const std::size_t h = hidden(cx, cy);
        if (h < best) best = h, bx = cx, by = cy;
      }
      out.hidden = best;
    }
    o << "<rect x=\"" << num(bx) << "\" y=\"" << num(by) << "\" width=\"" << num(lw) << "\" height=\"" << num(lh)
      << "\" fill=\"white\" fill-opacity=\"0.85\" stroke=\"#c0c0c0\"/>\n";
    double ly = by + 18;
    const double lx = bx + 8;
    for (std::size_t k = 0; k < spec.series.size(); ++k) {
      const auto& s = spec.series[k];
      if (s.label.empty()) continue;
      const char* colour = colour_of(s, k);
      if (draws_line(s))
        o << "<line x1=\"" << num(lx) << "\" y1=\"" << num(ly - 4) << "\" x2=\"" << num(lx + 20) << "\" y2=\""
          << num(ly - 4) << "\" stroke=\"" << colour << "\" stroke-width=\"2\"" << dash(s) << "/>\n";
      if (s.markers) marker(o, s.shape, lx + 10, ly - 4, colour);
      for (const auto& l : legend.lines[k]) {
        o << "<text x=\"" << num(lx + 26) << "\" y=\"" << num(ly) << "\">" << esc(l) << "</text>\n";
        ly += 16;
      }
    }
  }
  o << "</svg>\n";
  out.svg = o.str();
  return out;
}

}  // namespace

std::string render_plot(const PlotSpec& spec) {
  Rendered r = render_with(spec, Place::corner);
  if (r.hidden == 0) return r.svg;
  // Every corner hides data: the legend goes outside, beside the frame when it fits in 40 %
  // of the width without making the document taller, else under it.
  Rendered right = render_with(spec, Place::right);
  return right.fits ? right.svg : render_with(spec, Place::below).svg;
}

std::string render_snapshot(const Disks& f, const std::string& title) {
  const std::size_t n = std::min({f.x.size(), f.y.size(), f.radius.size()});
  double xlo = std::numeric_limits<double>::infinity(), xhi = -xlo, ylo = xlo, yhi = -xlo;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(f.x[i]) || !std::isfinite(f.y[i]) || !std::isfinite(f.radius[i])) continue;
    xlo = std::min(xlo, f.x[i] - f.radius[i]), xhi = std::max(xhi, f.x[i] + f.radius[i]);
    ylo = std::min(ylo, f.y[i] - f.radius[i]), yhi = std::max(yhi, f.y[i] + f.radius[i]);
  }
  if (!(xlo < xhi)) xlo = -1, xhi = 1;
  if (!(ylo < yhi)) ylo = -1, yhi = 1;
  const double W = 720, top = 32;
  const double scale = (W - 20) / std::max(xhi - xlo, (yhi - ylo) * 0.5);
  const double H = std::min(2000.0, (yhi - ylo) * scale + top + 10);
  std::ostringstream o;
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << num(W) << "\" height=\"" << num(H) << "\" viewBox=\"0 0 "
    << num(W) << ' ' << num(H) << "\" font-family=\"sans-serif\" font-size=\"13\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"10\" y=\"20\">" << esc(title) << " (t = " << esc(tick_label(f.t)) << " T)</text>\n";
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(f.x[i]) || !std::isfinite(f.y[i]) || !std::isfinite(f.radius[i])) continue;
    const std::int64_t g = i < f.grain.size() ? f.grain[i] : -1;
    std::string fill = "#9a9a9a";
    if (g >= 0) {
      // Golden-angle hues keep neighbouring grain ids apart; all five disks of a composite
      // grain share their grain's colour.
      const double hue = std::fmod(static_cast<double>(g) * 137.508, 360.0);
      fill = "hsl(" + num(hue) + ",60%,55%)";
    }
    o << "<circle cx=\"" << num(10 + (f.x[i] - xlo) * scale) << "\" cy=\"" << num(top + (yhi - f.y[i]) * scale)
      << "\" r=\"" << num(std::max(0.3, f.radius[i] * scale)) << "\" fill=\"" << fill
      << "\" stroke=\"black\" stroke-width=\"0.3\"/>\n";
  }
  o << "</svg>\n";
  return o.str();
}

}  // namespace granular::plot
