// Steady-state statistics: the stationarity test on block means, the transient's end, the
// mean with its autocorrelation-time error, and slip events (steady_state.hpp).
#include "granular/scenes/steady_state.hpp"

#include <algorithm>
#include <cmath>

#include "granular/scenes/analysis.hpp"

namespace granular::scenes {
namespace {

/// Walks the series' turning points (slip_events' rule) and calls on_fall(top_t, drop, duration,
/// confirmed) for each fall that meets the rule, the open one at the end with
/// confirmed = false; stops when on_fall returns false.
template <class F>
void scan_falls(std::span<const double> t, std::span<const double> v, const SlipRule& rule, F&& on_fall) {
  const std::size_t n = std::min(t.size(), v.size());
  if (n < 2) return;
  const auto meets = [&](double drop, double dur) { return drop >= rule.drop && (!(rule.max_duration > 0) || dur <= rule.max_duration); };
  bool falling = false;
  double hi = v[0], hi_t = t[0], lo = v[0], lo_t = t[0], top = 0, top_t = 0;
  for (std::size_t i = 1; i < n; ++i) {
    if (!falling) {
      if (v[i] > hi) hi = v[i], hi_t = t[i];
      if (hi - v[i] >= rule.reversal) {  // the maximum at hi is confirmed
        falling = true;
        top = hi, top_t = hi_t, lo = v[i], lo_t = t[i];
      }
    } else {
      if (v[i] < lo) lo = v[i], lo_t = t[i];
      if (v[i] - lo >= rule.reversal) {  // the minimum at lo is confirmed
        if (meets(top - lo, lo_t - top_t) && !on_fall(top_t, top - lo, lo_t - top_t, true)) return;
        falling = false;
        hi = v[i], hi_t = t[i];
      }
    }
  }
  if (falling && meets(top - lo, lo_t - top_t)) on_fall(top_t, top - lo, lo_t - top_t, false);
}

}  // namespace

WindowTest test_window(std::span<const double> t, std::span<const double> v, double start, const StationarityRule& rule) {
  WindowTest out;
  const int B = rule.blocks;
  if (B < 3 || !(rule.window > 0) || t.size() != v.size()) return out;
  const double block = rule.window / B, end = start + rule.window;
  const auto lo = static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), start) - t.begin());
  const auto hi = static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), end) - t.begin());
  std::vector<double> sum(static_cast<std::size_t>(B), 0.0);
  std::vector<std::size_t> count(static_cast<std::size_t>(B), 0);
  for (std::size_t i = lo; i < hi; ++i) {
    const auto b = static_cast<std::size_t>(std::clamp(static_cast<int>((t[i] - start) / block), 0, B - 1));
    sum[b] += v[i], ++count[b];
  }
  std::vector<double> centre, mean;
  for (int b = 0; b < B; ++b) {
    const auto k = static_cast<std::size_t>(b);
    if (count[k] < std::max<std::size_t>(1, rule.min_block_samples)) return out;
    centre.push_back(start + (b + 0.5) * block);
    mean.push_back(sum[k] / static_cast<double>(count[k]));
  }
  const LineFit f = fit_line(centre, mean);
  if (!f.ok) return out;
  out.testable = true;
  out.drift = f.slope * rule.window;
  out.drift_err = f.slope_err * rule.window;
  const MeanSd rest = mean_sd(std::span<const double>(mean).subspan(1));
  out.first_offset = mean.front() - rest.mean;
  out.first_offset_err = rest.sd * std::sqrt(1.0 + 1.0 / static_cast<double>(B - 1));
  const auto within = [&](double x, double err) { return std::fabs(x) <= rule.t_crit * err || std::fabs(x) <= rule.drift_floor; };
  out.stationary = within(out.drift, out.drift_err) && within(out.first_offset, out.first_offset_err);
  return out;
}

double transient_end(std::span<const double> t, std::span<const double> v, double t0, double t_now,
                     const StationarityRule& rule, std::size_t& tested) {
  if (!(rule.window > 0) || rule.blocks < 3) return -1.0;
  const double step = rule.window / rule.blocks;
  if (rule.gated) {
    // No window before the first fall has ended: the candidates before it are skipped.
    const double gate = first_fall_end(t, v, t0, t_now, rule.first_fall);
    if (gate < 0) return -1.0;
    tested = std::max(tested, static_cast<std::size_t>(std::ceil((gate - t0) / step - 1e-9)));
  }
  for (;; ++tested) {
    const double start = t0 + static_cast<double>(tested) * step;
    if (start + rule.window > t_now) return -1.0;
    if (test_window(t, v, start, rule).stationary) return start;
  }
}

CorrelatedMean correlated_mean(std::span<const double> v, double c) {
  CorrelatedMean out;
  out.n = v.size();
  if (v.empty()) return out;
  const MeanSd m = mean_sd(v);
  out.mean = m.mean, out.sd = m.sd;
  const std::size_t n = v.size();
  if (n < 2) return out;
  std::vector<double> x(n);
  double c0 = 0;
  for (std::size_t i = 0; i < n; ++i) x[i] = v[i] - m.mean, c0 += x[i] * x[i];
  if (!(c0 > 0)) return out;  // a constant series: its mean is exact
  double tau = 0.5;
  for (std::size_t k = 1; k <= n / 4; ++k) {
    double ck = 0;
    for (std::size_t i = 0; i + k < n; ++i) ck += x[i] * x[i + k];
    tau += ck / c0;
    if (static_cast<double>(k) >= c * tau) break;
  }
  out.tau_samples = std::max(0.5, tau);
  out.sem = m.sd * std::sqrt(2.0 * out.tau_samples / static_cast<double>(n));
  return out;
}

SlipEvents slip_events(std::span<const double> t, std::span<const double> v, const SlipRule& rule) {
  SlipEvents out;
  scan_falls(t, v, rule, [&](double top_t, double drop, double dur, bool) {
    out.start.push_back(top_t), out.size.push_back(drop), out.duration.push_back(dur);
    return true;
  });
  return out;
}

double first_fall_end(std::span<const double> t, std::span<const double> v, double t0, double t_now, const SlipRule& rule) {
  const std::size_t n = std::min(t.size(), v.size());
  const auto lo = static_cast<std::size_t>(std::lower_bound(t.begin(), t.begin() + static_cast<std::ptrdiff_t>(n), t0) - t.begin());
  const auto hi = static_cast<std::size_t>(std::upper_bound(t.begin(), t.begin() + static_cast<std::ptrdiff_t>(n), t_now) - t.begin());
  if (hi <= lo) return -1.0;
  double end = -1.0;
  // Only a confirmed fall: an open one may still deepen, and its end move, as data arrive.
  scan_falls(t.subspan(lo, hi - lo), v.subspan(lo, hi - lo), rule, [&](double top_t, double, double dur, bool confirmed) {
    if (confirmed) end = top_t + dur;
    return false;
  });
  return end;
}

}  // namespace granular::scenes
