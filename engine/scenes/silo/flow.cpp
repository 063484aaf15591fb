// The silo's pure analysis: block-mean flow rate, clog rule, Beverloo fit, truncated mean.
#include "silo/flow.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace granular::scenes {

FlowRate flow_rate(std::span<const double> t, std::span<const double> mass, double start, double end, int blocks) {
  FlowRate f;
  f.start = start, f.end = end;
  if (!(end > start)) {
    f.reason = "empty window";
    return f;
  }
  if (blocks < 2 || t.size() != mass.size()) {
    f.reason = "needs at least 2 blocks and one mass per time";
    return f;
  }
  const double len = (end - start) / blocks;
  std::vector<double> block_mass(static_cast<std::size_t>(blocks), 0.0);
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] < start || t[i] >= end) continue;
    const auto b = std::min<std::size_t>(static_cast<std::size_t>((t[i] - start) / len), block_mass.size() - 1);
    block_mass[b] += mass[i];
    f.mass += mass[i];
    ++f.grains;
  }
  double mean = 0;
  for (double m : block_mass) f.block_rates.push_back(m / len), mean += m / len / blocks;
  double ss = 0;
  for (double r : f.block_rates) ss += (r - mean) * (r - mean);
  f.rate = f.mass / (end - start);
  f.error = std::sqrt(ss / (blocks - 1) / blocks);
  f.ok = true;
  return f;
}

std::optional<double> ClogDetector::discharge(double t) {
  last_discharge = t;
  if (!clogged) return std::nullopt;
  clogged = false;
  return t - clog_start;
}

bool ClogDetector::poll(double t) {
  if (clogged || !(t - last_discharge > clog_time)) return false;
  clogged = true;
  clog_start = last_discharge;
  return true;
}

namespace {

struct Chi2 {
  double chi2 = 0.0, C = 0.0;
};

// For fixed k the model is linear in C: C = sum w W f / sum w f^2 with f = (D - k d)^n.
Chi2 chi2_at(double k, std::span<const double> D, std::span<const double> W, std::span<const double> err, double d,
             double n) {
  double swf = 0, sff = 0;
  for (std::size_t i = 0; i < D.size(); ++i) {
    const double f = std::pow(D[i] - k * d, n), w = 1.0 / (err[i] * err[i]);
    swf += w * W[i] * f, sff += w * f * f;
  }
  Chi2 c;
  c.C = swf / sff;
  for (std::size_t i = 0; i < D.size(); ++i) {
    const double r = (W[i] - c.C * std::pow(D[i] - k * d, n)) / err[i];
    c.chi2 += r * r;
  }
  return c;
}

}  // namespace

BeverlooFit fit_beverloo(std::span<const double> D, std::span<const double> W, std::span<const double> err, double d,
                         double exponent) {
  BeverlooFit fit;
  fit.exponent = exponent;
  const std::size_t n = D.size();
  if (n < 3 || W.size() != n || err.size() != n || !(d > 0) || !(exponent > 0)) {
    fit.reason = "needs 3 or more orifices with a rate and an error each, and d > 0";
    return fit;
  }
  for (std::size_t i = 0; i < n; ++i)
    if (!(err[i] > 0) || !std::isfinite(W[i]) || !(D[i] > 0)) {
      fit.reason = "every error must be > 0 and every orifice width > 0";
      return fit;
    }
  // k lies below min(D)/d (the law needs D - k d > 0). Scan, then refine the bracket of the
  // smallest chi2 by golden section.
  const double k_hi = *std::min_element(D.begin(), D.end()) / d;
  const double k_lo = -10.0;
  constexpr int kGrid = 2000;
  const double step = (k_hi - k_lo) / kGrid;
  int best = 0;
  double best_chi2 = INFINITY;
  for (int i = 0; i < kGrid; ++i) {  // the last grid point (k_hi) is excluded: D - k d = 0
    const double c2 = chi2_at(k_lo + i * step, D, W, err, d, exponent).chi2;
    if (c2 < best_chi2) best_chi2 = c2, best = i;
  }
  if (best == 0 || best == kGrid - 1) {
    fit.reason = "the smallest chi2 lies at the edge of k in [" + std::to_string(k_lo) + ", min(D)/d): no minimum";
    return fit;
  }
  double a = k_lo + (best - 1) * step, b = k_lo + (best + 1) * step;
  const double phi = (std::sqrt(5.0) - 1) / 2;
  for (int it = 0; it < 200 && b - a > 1e-12 * (1 + std::fabs(a)); ++it) {
    const double x1 = b - phi * (b - a), x2 = a + phi * (b - a);
    if (chi2_at(x1, D, W, err, d, exponent).chi2 < chi2_at(x2, D, W, err, d, exponent).chi2) b = x2;
    else a = x1;
  }
  fit.k = 0.5 * (a + b);
  const Chi2 at = chi2_at(fit.k, D, W, err, d, exponent);
  fit.C = at.C;
  fit.chi2 = at.chi2;
  fit.dof = static_cast<int>(n) - 2;
  // Covariance (J^T J)^-1 of the weighted residuals' Jacobian in (C, k).
  double jcc = 0, jck = 0, jkk = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double u = D[i] - fit.k * d;
    const double dC = std::pow(u, exponent) / err[i];
    const double dk = -fit.C * exponent * std::pow(u, exponent - 1) * d / err[i];
    jcc += dC * dC, jck += dC * dk, jkk += dk * dk;
    fit.residuals.push_back((W[i] - fit.C * std::pow(u, exponent)) / err[i]);
  }
  const double det = jcc * jkk - jck * jck;
  if (!(det > 0)) {
    fit.reason = "singular covariance";
    return fit;
  }
  fit.C_err = std::sqrt(jkk / det);
  fit.k_err = std::sqrt(jcc / det);
  fit.ok = true;
  return fit;
}

Moments truncated_normal_moments(double mean, double sd, double lo, double hi) {
  Moments m;
  if (!(sd > 0)) {
    m.mean = std::clamp(mean, lo, hi);
    m.mean_square = m.mean * m.mean;
    return m;
  }
  const auto pdf = [](double z) { return std::exp(-0.5 * z * z) / std::sqrt(2 * std::numbers::pi); };
  const auto cdf = [](double z) { return 0.5 * std::erfc(-z / std::numbers::sqrt2); };
  const double a = (lo - mean) / sd, b = (hi - mean) / sd, Z = cdf(b) - cdf(a);
  const double shift = (pdf(a) - pdf(b)) / Z;
  m.mean = mean + sd * shift;
  const double var = sd * sd * (1 + (a * pdf(a) - b * pdf(b)) / Z - shift * shift);
  m.mean_square = var + m.mean * m.mean;
  return m;
}

}  // namespace granular::scenes
