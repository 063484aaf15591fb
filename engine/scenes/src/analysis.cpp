#include "granular/scenes/analysis.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

namespace granular::scenes {

// ---------------- shape ----------------
double shape_value(double x) {
  const double r_max = x / std::numbers::sqrt2 + 1.0;  // in units of r
  const double r_min = x <= kShapeRatioMax ? x / 2.0 + 1.0 : x / std::numbers::sqrt2 - 1.0;
  return 1.0 - r_min / r_max;
}

double ratio_from_shape(double S, bool above) {
  // S rises monotonically on (2, 9.657] and falls beyond: bisection on the chosen branch.
  double lo = above ? kShapeRatioMax : 2.0;
  double hi = above ? 1e6 : kShapeRatioMax;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    const bool below_target = shape_value(mid) < S;
    if (below_target == !above) lo = mid;
    else hi = mid;
  }
  return 0.5 * (lo + hi);
}

double composite_mass(double L, double x, double rho) {
  const double r = L / x;
  const double r_m = L / std::numbers::sqrt2 - r;
  return rho * std::numbers::pi * (4.0 * r * r + r_m * r_m);
}

double fixed_mass_density_factor(double x, double x_ref) {
  return composite_mass(1.0, x_ref, 1.0) / composite_mass(1.0, x, 1.0);
}

// ---------------- drum ----------------
double drum_theta(double com_x, double com_y, double centre_x, double centre_y) {
  const double dx = com_x - centre_x, dy = com_y - centre_y;
  // Angle of (dx, dy) from -y, counted positive towards -x.
  return std::atan2(-dx, -dy);
}

std::vector<std::size_t> surface_layer(std::span<const double> x, std::span<const double> y, double cx,
                                       double cy, double theta, double column_width, double depth) {
  const std::size_t n = std::min(x.size(), y.size());
  std::vector<std::size_t> out;
  if (n == 0 || !(column_width > 0.0)) return out;
  // Rotating counter-clockwise by theta makes a surface that rises towards -x horizontal.
  const double c = std::cos(theta), s = std::sin(theta);
  std::vector<double> xr(n), yr(n);
  double lo = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = x[i] - cx, dy = y[i] - cy;
    xr[i] = c * dx - s * dy;
    yr[i] = s * dx + c * dy;
    lo = std::min(lo, xr[i]);
  }
  std::vector<double> top;
  std::vector<std::size_t> col(n);
  for (std::size_t i = 0; i < n; ++i) {
    col[i] = static_cast<std::size_t>(std::floor((xr[i] - lo) / column_width));
    if (col[i] >= top.size()) top.resize(col[i] + 1, -std::numeric_limits<double>::infinity());
    top[col[i]] = std::max(top[col[i]], yr[i]);
  }
  for (std::size_t i = 0; i < n; ++i)
    if (yr[i] >= top[col[i]] - depth) out.push_back(i);
  return out;
}

// ---------------- heap ----------------
HeapProfile heap_profile(std::span<const double> x, std::span<const double> y, std::span<const double> r,
                         double x_lo, double x_hi, double w, double base_y) {
  HeapProfile p;
  if (!(w > 0.0) || !(x_hi > x_lo)) return p;
  const auto ncol = static_cast<std::size_t>(std::ceil((x_hi - x_lo) / w));
  p.x.resize(ncol);
  p.h.assign(ncol, 0.0);
  for (std::size_t k = 0; k < ncol; ++k) p.x[k] = x_lo + (static_cast<double>(k) + 0.5) * w;
  const std::size_t n = std::min({x.size(), y.size(), r.size()});
  for (std::size_t i = 0; i < n; ++i) {
    // A disk covers every column whose centre line crosses it; its top there is the chord height.
    const double k_lo = std::ceil((x[i] - r[i] - x_lo) / w - 0.5);
    const double k_hi = std::floor((x[i] + r[i] - x_lo) / w - 0.5);
    for (double kd = std::max(0.0, k_lo); kd <= k_hi && kd < static_cast<double>(ncol); kd += 1.0) {
      const auto k = static_cast<std::size_t>(kd);
      const double dx = p.x[k] - x[i];
      const double top = y[i] + std::sqrt(std::max(0.0, r[i] * r[i] - dx * dx)) - base_y;
      p.h[k] = std::max(p.h[k], top);
    }
  }
  return p;
}

LineFit fit_line(std::span<const double> x, std::span<const double> y, std::span<const double> w) {
  LineFit f;
  const std::size_t n = std::min(x.size(), y.size());
  if (n < 2 || (!w.empty() && w.size() < n)) return f;
  const auto wt = [&](std::size_t i) { return w.empty() ? 1.0 : w[i]; };
  double sw = 0, mx = 0, my = 0;
  for (std::size_t i = 0; i < n; ++i) sw += wt(i), mx += wt(i) * x[i], my += wt(i) * y[i];
  if (!(sw > 0)) return f;
  mx /= sw;
  my /= sw;
  double sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < n; ++i) sxx += wt(i) * (x[i] - mx) * (x[i] - mx), sxy += wt(i) * (x[i] - mx) * (y[i] - my);
  if (!(sxx > 0)) return f;
  f.slope = sxy / sxx;
  f.intercept = my - f.slope * mx;
  if (n > 2) {
    double ss = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double e = y[i] - f.intercept - f.slope * x[i];
      ss += wt(i) * e * e;
    }
    // Relative weights: the weighted scatter about the line sets the unit variance.
    const double s2 = ss / static_cast<double>(n - 2);
    f.slope_err = std::sqrt(s2 / sxx);
    f.intercept_err = std::sqrt(s2 * (1.0 / sw + mx * mx / sxx));
  }
  f.ok = true;
  return f;
}

MeanSd mean_sd(std::span<const double> v) {
  MeanSd m;
  m.n = v.size();
  if (v.empty()) return m;
  for (double a : v) m.mean += a;
  m.mean /= static_cast<double>(v.size());
  if (v.size() > 1) {
    double ss = 0;
    for (double a : v) ss += (a - m.mean) * (a - m.mean);
    m.sd = std::sqrt(ss / static_cast<double>(v.size() - 1));
    m.sem = m.sd / std::sqrt(static_cast<double>(v.size()));
  }
  return m;
}

SlopeFit heap_slope(const HeapProfile& p, double tip_fraction, double foot_fraction) {
  SlopeFit f;
  if (p.h.empty()) {
    f.reason = "empty profile";
    return f;
  }
  const auto tip = static_cast<std::size_t>(std::max_element(p.h.begin(), p.h.end()) - p.h.begin());
  const double H = p.h[tip];
  f.tip_x = p.x[tip];
  f.height = H;
  if (!(H > 0.0)) {
    f.reason = "no heap above the base";
    return f;
  }
  const double lo = foot_fraction * H, hi = (1.0 - tip_fraction) * H;
  std::vector<double> lx, lh, rx, rh;
  for (std::size_t k = 0; k < p.h.size(); ++k) {
    if (p.h[k] < lo || p.h[k] > hi) continue;
    if (k < tip) lx.push_back(p.x[k]), lh.push_back(p.h[k]);
    else if (k > tip) rx.push_back(p.x[k]), rh.push_back(p.h[k]);
  }
  f.left_points = lx.size();
  f.right_points = rx.size();
  if (lx.size() < 3 || rx.size() < 3) {
    f.reason = "fewer than 3 columns on a flank (left " + std::to_string(lx.size()) + ", right " +
               std::to_string(rx.size()) + ")";
    return f;
  }
  const LineFit L = fit_line(lx, lh), R = fit_line(rx, rh);
  if (!L.ok || !R.ok) {
    f.reason = "degenerate flank";
    return f;
  }
  const double deg = 180.0 / std::numbers::pi;
  // d atan(b)/db = 1/(1+b^2) carries the slope error into the angle.
  f.left_deg = std::atan(L.slope) * deg;
  f.left_err_deg = L.slope_err / (1.0 + L.slope * L.slope) * deg;
  f.right_deg = -std::atan(R.slope) * deg;
  f.right_err_deg = R.slope_err / (1.0 + R.slope * R.slope) * deg;
  f.phi_deg = 0.5 * (f.left_deg + f.right_deg);
  f.phi_err_deg = 0.5 * std::hypot(f.left_err_deg, f.right_err_deg);
  f.ok = true;
  return f;
}

// ---------------- power laws ----------------
namespace {

/// Hurwitz zeta(s, q) = sum_{k>=0} (k+q)^-s for s > 1, q >= 1: direct sum, then the
/// Euler-Maclaurin tail (three Bernoulli terms; relative error < 1e-12 for a >= 20).
double hurwitz_zeta(double s, double q) {
  double sum = 0.0;
  constexpr int kDirect = 20;
  for (int k = 0; k < kDirect; ++k) sum += std::pow(q + k, -s);
  const double a = q + kDirect;
  double tail = std::pow(a, 1.0 - s) / (s - 1.0) + 0.5 * std::pow(a, -s);
  // B2/2! s a^(-s-1), B4/4! s(s+1)(s+2) a^(-s-3), B6/6! s..(s+4) a^(-s-5)
  tail += (1.0 / 12.0) * s * std::pow(a, -s - 1.0);
  tail -= (1.0 / 720.0) * s * (s + 1) * (s + 2) * std::pow(a, -s - 3.0);
  tail += (1.0 / 30240.0) * s * (s + 1) * (s + 2) * (s + 3) * (s + 4) * std::pow(a, -s - 5.0);
  return sum + tail;
}

double log_likelihood(double alpha, double x_min, std::size_t n, double sum_log) {
  return -static_cast<double>(n) * std::log(hurwitz_zeta(alpha, x_min)) - alpha * sum_log;
}

struct MleResult {
  double alpha = 0, error = 0, ks = 1;
};

MleResult mle_at(const std::vector<double>& sorted_tail, double x_min) {
  const std::size_t n = sorted_tail.size();
  double sum_log = 0;
  for (double v : sorted_tail) sum_log += std::log(v);
  // The log-likelihood is concave in alpha (ln zeta is convex): golden-section search.
  double a = 1.0001, b = 12.0;
  const double gr = (std::sqrt(5.0) - 1.0) / 2.0;
  double c = b - gr * (b - a), d = a + gr * (b - a);
  double fc = log_likelihood(c, x_min, n, sum_log), fd = log_likelihood(d, x_min, n, sum_log);
  for (int i = 0; i < 100; ++i) {
    if (fc > fd) b = d, d = c, fd = fc, c = b - gr * (b - a), fc = log_likelihood(c, x_min, n, sum_log);
    else a = c, c = d, fc = fd, d = a + gr * (b - a), fd = log_likelihood(d, x_min, n, sum_log);
  }
  MleResult r;
  r.alpha = 0.5 * (a + b);
  const double h = 1e-4;
  const double l0 = log_likelihood(r.alpha, x_min, n, sum_log);
  const double lp = log_likelihood(r.alpha + h, x_min, n, sum_log);
  const double lm = log_likelihood(std::max(1.00001, r.alpha - h), x_min, n, sum_log);
  const double curv = -(lp - 2 * l0 + lm) / (h * h);
  r.error = curv > 0 ? 1.0 / std::sqrt(curv) : std::numeric_limits<double>::infinity();
  // KS distance between the empirical and the fitted CDF on the tail.
  const double z0 = hurwitz_zeta(r.alpha, x_min);
  double ks = 0;
  for (std::size_t i = 0; i < n;) {
    std::size_t j = i;
    while (j < n && sorted_tail[j] == sorted_tail[i]) ++j;
    const double emp = static_cast<double>(j) / static_cast<double>(n);
    const double model = 1.0 - hurwitz_zeta(r.alpha, sorted_tail[i] + 1.0) / z0;
    const double emp_below = static_cast<double>(i) / static_cast<double>(n);
    const double model_below = 1.0 - hurwitz_zeta(r.alpha, sorted_tail[i]) / z0;
    ks = std::max({ks, std::fabs(emp - model), std::fabs(emp_below - model_below)});
    i = j;
  }
  r.ks = ks;
  return r;
}

std::vector<double> positive_integers(std::span<const double> sizes) {
  std::vector<double> v;
  for (double s : sizes)
    if (s >= 1.0 && std::isfinite(s)) v.push_back(std::round(s));
  std::sort(v.begin(), v.end());
  return v;
}

}  // namespace

PowerLawFit fit_power_law_mle(std::span<const double> sizes, double x_min, std::size_t min_tail) {
  PowerLawFit f;
  const std::vector<double> v = positive_integers(sizes);
  if (v.size() < std::max<std::size_t>(min_tail, 2)) {
    f.reason = "fewer than " + std::to_string(std::max<std::size_t>(min_tail, 2)) + " sizes";
    return f;
  }
  std::vector<double> candidates;
  if (x_min > 0) candidates.push_back(std::round(x_min));
  else {
    for (std::size_t i = 0; i < v.size(); ++i)
      if ((i == 0 || v[i] != v[i - 1]) && v.size() - i >= min_tail) candidates.push_back(v[i]);
  }
  bool have = false;
  MleResult best;
  double best_xmin = 1;
  for (double xm : candidates) {
    const auto first = std::lower_bound(v.begin(), v.end(), xm);
    std::vector<double> tail(first, v.end());
    if (tail.size() < 2) continue;
    // A tail of one repeated value has no power-law information.
    if (tail.front() == tail.back()) continue;
    const MleResult r = mle_at(tail, xm);
    if (!have || r.ks < best.ks) best = r, best_xmin = xm, have = true;
  }
  if (!have) {
    f.reason = "no cut-off leaves a tail with two distinct sizes";
    return f;
  }
  f.ok = true;
  f.exponent = -best.alpha;
  f.error = best.error;
  f.x_min = best_xmin;
  f.n_tail = static_cast<std::size_t>(v.end() - std::lower_bound(v.begin(), v.end(), best_xmin));
  f.ks = best.ks;
  return f;
}

std::vector<LogBin> log_histogram(std::span<const double> sizes, int bins_per_decade) {
  std::vector<LogBin> bins;
  const std::vector<double> v = positive_integers(sizes);
  if (v.empty() || bins_per_decade < 1) return bins;
  const double b = std::pow(10.0, 1.0 / bins_per_decade);
  std::vector<double> edges{1.0};
  for (int k = 1; edges.back() <= v.back(); ++k) {
    const double e = std::ceil(std::pow(b, k) - 1e-9);
    if (e > edges.back()) edges.push_back(e);
  }
  for (std::size_t k = 0; k + 1 < edges.size(); ++k) {
    LogBin bin;
    bin.lo = edges[k];
    bin.hi = edges[k + 1];
    bin.centre = std::sqrt(bin.lo * (bin.hi - 1.0));
    const auto c = std::lower_bound(v.begin(), v.end(), bin.hi) - std::lower_bound(v.begin(), v.end(), bin.lo);
    bin.count = static_cast<double>(c);
    bin.density = bin.count / (bin.hi - bin.lo) / static_cast<double>(v.size());
    bins.push_back(bin);
  }
  return bins;
}

PowerLawFit fit_power_law_lsq(std::span<const double> sizes, int bins_per_decade) {
  PowerLawFit f;
  std::vector<double> lx, ly, w;
  // Weighted by count: unweighted, the tail's bins of one or two avalanches pulled the pooled
  // quick-run slope from -1.45 to -2.06 (docs/reproduction.md, fig. 5).
  for (const auto& bin : log_histogram(sizes, bins_per_decade))
    if (bin.count > 0) lx.push_back(std::log10(bin.centre)), ly.push_back(std::log10(bin.density)), w.push_back(bin.count);
  if (lx.size() < 3) {
    f.reason = "fewer than 3 non-empty log bins";
    return f;
  }
  const LineFit L = fit_line(lx, ly, w);
  if (!L.ok) {
    f.reason = "degenerate histogram";
    return f;
  }
  f.ok = true;
  f.exponent = L.slope;
  f.error = L.slope_err;
  f.log10_at_1 = L.intercept;
  f.x_min = 1.0;
  f.n_tail = positive_integers(sizes).size();
  return f;
}

double decades_spanned(std::span<const double> sizes) {
  const auto v = positive_integers(sizes);
  if (v.empty()) return 0.0;
  return std::log10(v.back() / v.front());
}

// ---------------- Omega ~ (Theta - Theta_c)^m ----------------
namespace {

struct LinearPart {
  double theta_c = 0, B = 0, chi2 = std::numeric_limits<double>::infinity();
};

LinearPart solve_linear(const std::vector<double>& om, const std::vector<double>& th,
                        const std::vector<double>& w, double p) {
  // Weighted least squares of theta = theta_c + B omega^p for fixed p.
  double S = 0, Sx = 0, Sy = 0, Sxx = 0, Sxy = 0;
  for (std::size_t i = 0; i < om.size(); ++i) {
    const double u = std::pow(om[i], p);
    S += w[i], Sx += w[i] * u, Sy += w[i] * th[i], Sxx += w[i] * u * u, Sxy += w[i] * u * th[i];
  }
  LinearPart r;
  const double det = S * Sxx - Sx * Sx;
  if (!(std::fabs(det) > 0)) return r;
  r.B = (S * Sxy - Sx * Sy) / det;
  r.theta_c = (Sy - r.B * Sx) / S;
  r.chi2 = 0;
  for (std::size_t i = 0; i < om.size(); ++i) {
    const double e = th[i] - r.theta_c - r.B * std::pow(om[i], p);
    r.chi2 += w[i] * e * e;
  }
  return r;
}

bool invert3(const std::array<std::array<double, 3>, 3>& a, std::array<std::array<double, 3>, 3>& inv) {
  const double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
                     a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                     a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
  if (!(std::fabs(det) > 0) || !std::isfinite(det)) return false;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const int i1 = (j + 1) % 3, i2 = (j + 2) % 3, j1 = (i + 1) % 3, j2 = (i + 2) % 3;
      inv[i][j] = (a[i1][j1] * a[i2][j2] - a[i1][j2] * a[i2][j1]) / det;
    }
  return true;
}

}  // namespace

CriticalFit fit_critical(std::span<const double> omega, std::span<const double> theta,
                         std::span<const double> theta_err) {
  CriticalFit f;
  std::vector<double> om, th, w;
  for (std::size_t i = 0; i < std::min(omega.size(), theta.size()); ++i) {
    if (!(omega[i] > 0) || !std::isfinite(theta[i])) continue;
    om.push_back(omega[i]);
    th.push_back(theta[i]);
    const double e = i < theta_err.size() ? theta_err[i] : 0.0;
    w.push_back(e > 0 ? 1.0 / (e * e) : 1.0);
  }
  if (om.size() < 4) {
    f.reason = "needs 4 points with Omega > 0";
    return f;
  }
  // Scan p = 1/m on a log grid, then refine by golden section around the best cell.
  const int kGrid = 400;
  const double lp_lo = std::log(kCriticalScanLo), lp_hi = std::log(kCriticalScanHi);
  int best = 0;
  double best_chi2 = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= kGrid; ++k) {
    const double p = std::exp(lp_lo + (lp_hi - lp_lo) * k / kGrid);
    const double c = solve_linear(om, th, w, p).chi2;
    if (c < best_chi2) best_chi2 = c, best = k;
  }
  double a = std::exp(lp_lo + (lp_hi - lp_lo) * std::max(0, best - 1) / kGrid);
  double b = std::exp(lp_lo + (lp_hi - lp_lo) * std::min(kGrid, best + 1) / kGrid);
  const double gr = (std::sqrt(5.0) - 1.0) / 2.0;
  double c = b - gr * (b - a), d = a + gr * (b - a);
  double fc = solve_linear(om, th, w, c).chi2, fd = solve_linear(om, th, w, d).chi2;
  for (int i = 0; i < 100; ++i) {
    if (fc < fd) b = d, d = c, fd = fc, c = b - gr * (b - a), fc = solve_linear(om, th, w, c).chi2;
    else a = c, c = d, fc = fd, d = a + gr * (b - a), fd = solve_linear(om, th, w, d).chi2;
  }
  const double p = 0.5 * (a + b);
  const LinearPart lin = solve_linear(om, th, w, p);
  if (!std::isfinite(lin.chi2)) {
    f.reason = "degenerate Omega values";
    return f;
  }
  // Covariance of (theta_c, B, p) from the Jacobian at the optimum.
  std::array<std::array<double, 3>, 3> A{};
  for (std::size_t i = 0; i < om.size(); ++i) {
    const double u = std::pow(om[i], p);
    const std::array<double, 3> J{1.0, u, lin.B * u * std::log(om[i])};
    for (int r = 0; r < 3; ++r)
      for (int s = 0; s < 3; ++s) A[r][s] += w[i] * J[r] * J[s];
  }
  std::array<std::array<double, 3>, 3> cov{};
  f.dof = static_cast<int>(om.size()) - 3;
  f.chi2 = lin.chi2;
  f.theta_c = lin.theta_c;
  f.amplitude = lin.B;
  f.m = 1.0 / p;
  if (!invert3(A, cov)) {
    f.reason = "singular covariance (B = 0: Theta does not depend on Omega)";
    return f;
  }
  const double scale = f.dof > 0 ? std::max(1e-300, lin.chi2 / f.dof) : 1.0;
  f.theta_c_err = std::sqrt(std::max(0.0, cov[0][0] * scale));
  const double p_err = std::sqrt(std::max(0.0, cov[2][2] * scale));
  f.m_err = p_err / (p * p);  // m = 1/p
  f.ok = true;
  return f;
}

}  // namespace granular::scenes
