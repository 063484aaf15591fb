// The test equation stepped with the engine's kernels, its one-step matrix and spectral radius,
// the measurement of each scheme's enforced region and the lookup of the precomputed table.
#include "granular/engine/stability_region.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "granular/engine/integrator.hpp"

namespace granular::engine {

std::span<const SchemeVariant> scheme_variants() {
  static constexpr SchemeVariant kVariants[] = {
      {Scheme::velocity_verlet, Corrector::velocity_dependent, "velocity_verlet"},
      {Scheme::gear3, Corrector::velocity_dependent, "gear3"},
      {Scheme::gear4, Corrector::velocity_dependent, "gear4"},
      {Scheme::gear5, Corrector::position_only, "gear5_pos"},
      {Scheme::gear5, Corrector::velocity_dependent, "gear5_vel"},
      {Scheme::gear6, Corrector::position_only, "gear6_pos"},
      {Scheme::gear6, Corrector::velocity_dependent, "gear6_vel"},
      {Scheme::implicit_damping, Corrector::velocity_dependent, "implicit_damping"}};
  return kVariants;
}

TestEquation::TestEquation(Scheme scheme, Corrector corrector, double omega, double gamma, double dt)
    : scheme_(scheme), c_(gear_coefficients(scheme, corrector).c), size_(scheme_values(scheme)),
      omega_(omega), gamma_(gamma), dt_(dt) {}

namespace {

template <int V>
void gear_step(std::array<double, 6>& s, const std::array<double, 6>& c, double w, double g, double dt) {
  double* r[4] = {&s[2], &s[3], &s[4], &s[5]};
  double x = s[0], v = s[1];
  gear_predict<V>(x, v, r, 0, dt, 1.0 / dt);
  const double a = -w * w * x - g * v;
  gear_correct<V>(x, v, r, 0, a, 0.5 * dt * dt, 1.0 / dt, c);
  s[0] = x;
  s[1] = v;
}

}  // namespace

void TestEquation::step(std::array<double, 6>& s) const {
  switch (scheme_) {
    case Scheme::velocity_verlet: {
      verlet_predict(s[0], s[1], s[2], dt_);
      const double a = -omega_ * omega_ * s[0] - gamma_ * s[1];
      verlet_correct(s[1], s[2], a, dt_);
      return;
    }
    case Scheme::gear3: return gear_step<3>(s, c_, omega_, gamma_, dt_);
    case Scheme::gear4: return gear_step<4>(s, c_, omega_, gamma_, dt_);
    case Scheme::gear5: return gear_step<5>(s, c_, omega_, gamma_, dt_);
    case Scheme::gear6: return gear_step<6>(s, c_, omega_, gamma_, dt_);
    case Scheme::implicit_damping: return implicit_oscillator_step(s[0], s[1], omega_, gamma_, dt_);
  }
}

std::array<double, 6> TestEquation::start(double x0, double v0) const {
  std::array<double, 6> s{x0, v0, 0, 0, 0, 0};
  // Derivatives of the exact solution: d_{k+2} = -omega^2 d_k - gamma d_{k+1}.
  double d[6] = {x0, v0, 0, 0, 0, 0};
  for (int k = 2; k < 6; ++k) d[k] = -omega_ * omega_ * d[k - 2] - gamma_ * d[k - 1];
  if (scheme_ == Scheme::velocity_verlet) {
    s[2] = d[2];
    return s;
  }
  if (scheme_ == Scheme::implicit_damping) return s;  // x and v alone
  double fact = 1.0, dtk = dt_;  // as integrate_oscillator(), so that both runs agree bit for bit
  for (int k = 2; k < size_; ++k) {
    fact *= k;
    dtk *= dt_;
    s[static_cast<std::size_t>(k)] = d[k] * dtk / fact;
  }
  return s;
}

std::vector<double> one_step_matrix(Scheme scheme, Corrector corrector, double omega_dt, double gamma_dt) {
  const TestEquation eq(scheme, corrector, omega_dt, gamma_dt, 1.0);
  const std::size_t n = static_cast<std::size_t>(eq.size());
  std::vector<double> m(n * n);
  for (std::size_t j = 0; j < n; ++j) {
    std::array<double, 6> s{};
    s[j] = 1.0;
    eq.step(s);
    for (std::size_t i = 0; i < n; ++i) m[j * n + i] = s[i];
  }
  return m;
}

namespace {

template <int N>
double radius_of(const std::vector<double>& m) {
  const Eigen::Map<const Eigen::Matrix<double, N, N>> M(m.data());
  const Eigen::EigenSolver<Eigen::Matrix<double, N, N>> es(M, false);
  double r = 0.0;
  for (int i = 0; i < N; ++i) r = std::max(r, std::abs(es.eigenvalues()[i]));
  return r;
}

}  // namespace

double spectral_radius(Scheme scheme, Corrector corrector, double omega_dt, double gamma_dt) {
  const std::vector<double> m = one_step_matrix(scheme, corrector, omega_dt, gamma_dt);
  switch (scheme_values(scheme)) {
    case 2: return radius_of<2>(m);
    case 3: return radius_of<3>(m);
    case 4: return radius_of<4>(m);
    case 5: return radius_of<5>(m);
    default: return radius_of<6>(m);
  }
}

RegionPolicy region_policy(Scheme scheme, Corrector corrector) {
  // Measured (docs/stability.md): on the undamped axis rho - 1 grows as 0.04-0.06 (omega dt)^6
  // for Gear 5 and 0.07 (omega dt)^8 for Gear 6 with c0 = 3/20, above round-off from
  // omega dt ~ 0.01-0.02; tests/engine/test_stability_region.cpp checks this split.
  const bool amplifies = scheme == Scheme::gear5 ||
                         (scheme == Scheme::gear6 && corrector == Corrector::position_only);
  if (amplifies) return {false, kStatedGrowthPerStep};
  return {true, kRoundoffTolerance};
}

double region_ray(int k) {
  return std::pow(10.0, RegionTable::kFirstDecade + static_cast<double>(k) / RegionTable::kRaysPerDecade);
}

namespace {
constexpr double kImplicitOmegaDt = 1.99999;  // 2 rounded down to 6 digits
}  // namespace

const RegionTable& implicit_damping_table() {
  static const RegionTable t = [] {
    RegionTable r;
    r.omega_dt_axis = kImplicitOmegaDt;
    r.gamma_dt_axis = std::numeric_limits<double>::infinity();
    r.omega_dt.fill(kImplicitOmegaDt);
    return r;
  }();
  return t;
}

double stable_dt(Scheme scheme, Corrector corrector, double omega, double gamma) {
  if (!(omega > 0.0) && !(gamma > 0.0)) return std::numeric_limits<double>::infinity();
  // The springs alone bound implicit_damping, at any damping.
  if (scheme == Scheme::implicit_damping)
    return omega > 0.0 ? kImplicitOmegaDt / omega : std::numeric_limits<double>::infinity();
  const RegionTable& t = region_table(scheme, corrector);
  if (!(gamma > 0.0)) return t.omega_dt_axis / omega;
  if (!(omega > 0.0)) return t.gamma_dt_axis / gamma;
  const double q = gamma / omega;
  constexpr int last = RegionTable::kRays - 1;
  double s;  // omega*dt on the ray gamma/omega = q
  if (q <= region_ray(0)) {
    s = t.omega_dt[0];  // the point is in ray 0's rectangle up to its width
  } else if (q >= region_ray(last)) {
    s = region_ray(last) * t.omega_dt[last] / q;  // ... or below the last one's height
  } else {
    int k = static_cast<int>((std::log10(q) - RegionTable::kFirstDecade) * RegionTable::kRaysPerDecade);
    k = std::clamp(k, 0, last - 1);
    while (k > 0 && q < region_ray(k)) --k;
    while (k < last - 1 && q > region_ray(k + 1)) ++k;
    const std::size_t i = static_cast<std::size_t>(k);
    // q_k <= q <= q_{k+1}: the ray leaves rectangle k through its top, rectangle k+1
    // through its side; both rectangles are inside the region.
    s = std::max(region_ray(k) * t.omega_dt[i] / q, t.omega_dt[i + 1]);
  }
  return s / omega;
}

// ---- measurement ----

namespace {

template <class Outside>
double bisect_exit(Outside outside, double inside, double out) {
  while (out - inside > 1e-12 * std::max(1.0, inside)) {
    const double mid = 0.5 * (inside + out);
    (outside(mid) ? out : inside) = mid;
  }
  return inside;
}

double round_down6(double v) {
  if (!(v > 0.0)) return 0.0;
  const double e = std::pow(10.0, 5 - std::floor(std::log10(v)));
  return std::floor(v * e) / e;
}

}  // namespace

double horizontal_exit(Scheme scheme, Corrector corrector, double b, double tol, double a_cap, double da) {
  const auto outside = [&](double a) { return !(spectral_radius(scheme, corrector, a, b) <= 1.0 + tol); };
  if (outside(0.0)) return 0.0;
  for (double a = 0.0; a < a_cap;) {
    const double next = std::min(a + da, a_cap);
    if (outside(next)) return bisect_exit(outside, a, next);
    a = next;
  }
  return a_cap;
}

double ray_exit(Scheme scheme, Corrector corrector, double q, double tol, double s_cap, double ds_rel) {
  const auto outside = [&](double s) { return !(spectral_radius(scheme, corrector, s, q * s) <= 1.0 + tol); };
  double s = 1e-4;
  if (outside(s)) return bisect_exit(outside, 0.0, s);
  while (s < s_cap) {
    const double next = std::min(s * (1.0 + ds_rel), s_cap);
    if (outside(next)) return bisect_exit(outside, s, next);
    s = next;
  }
  return s_cap;
}

namespace {
// Every explicit scheme's pure damper leaves the region below gamma dt = 1.01; the linear scan
// stops at 10, and a scheme still inside there is searched by doubling up to the cap.
constexpr double kDamperScanEnd = 10.0;
constexpr double kDamperAxisCap = 1e6;
}  // namespace

CoreProfile measure_core(Scheme scheme, Corrector corrector, double tol, int cells, double da) {
  CoreProfile core;
  // The pure damper's limit bounds the grid: past it (0, b) is outside and a_hat = 0.
  const auto outside_axis = [&](double b) {
    return !(spectral_radius(scheme, corrector, 0.0, b) <= 1.0 + tol);
  };
  double b = 0.0;
  while (!outside_axis(b + 0.01) && b < kDamperScanEnd) b += 0.01;
  if (b < kDamperScanEnd) {
    core.gamma_dt_axis = bisect_exit(outside_axis, b, b + 0.01);
  } else {
    // No exit in the scan (implicit_damping): doublings up to kDamperAxisCap, which stands for
    // "no exit found" (a table then bounds gamma*dt only there, far beyond any ray's corner).
    while (b < kDamperAxisCap && !outside_axis(std::min(2.0 * b, kDamperAxisCap))) b = std::min(2.0 * b, kDamperAxisCap);
    core.gamma_dt_axis = b >= kDamperAxisCap ? kDamperAxisCap : bisect_exit(outside_axis, b, 2.0 * b);
  }
  core.db = core.gamma_dt_axis / cells;
  // An exit beyond the running minimum does not move a_hat: scan only up to it (and a bit
  // further, so that a_hat(0) itself is measured rather than capped).
  double a_cap = 4.0;
  for (int j = 0; j <= cells + 1; ++j) {
    const double a = j > cells ? 0.0 : horizontal_exit(scheme, corrector, j * core.db, tol, a_cap, da);
    const double a_hat = core.a_hat.empty() ? a : std::min(core.a_hat.back(), a);
    core.a_hat.push_back(a_hat);
    a_cap = std::min(a_cap, a_hat + da);
  }
  return core;
}

double core_on_ray(const CoreProfile& core, double q) {
  if (!(q > 0.0)) return core.a_hat.front();
  double best = 0.0;
  for (std::size_t j = 1; j < core.a_hat.size(); ++j) {
    const double lo = static_cast<double>(j - 1) * core.db / q, hi = static_cast<double>(j) * core.db / q;
    if (core.a_hat[j] >= hi) {
      best = hi;
      continue;
    }
    if (core.a_hat[j] > lo) best = core.a_hat[j];
    break;
  }
  return best;
}

RegionTable region_table_from(const CoreProfile& core) {
  RegionTable t;
  t.omega_dt_axis = round_down6(core.a_hat.front());
  t.gamma_dt_axis = round_down6(core.gamma_dt_axis);
  for (int k = 0; k < RegionTable::kRays; ++k)
    t.omega_dt[static_cast<std::size_t>(k)] = round_down6(core_on_ray(core, region_ray(k)));
  // The core's corners rise in gamma*dt from ray to ray; the grid and the rounding can break
  // that by a digit, and stable_dt() would then grow with the damping: lower the earlier
  // corner instead (never raise one).
  for (int k = RegionTable::kRays - 2; k >= 0; --k) {
    const std::size_t i = static_cast<std::size_t>(k);
    const double cap = region_ray(k + 1) * t.omega_dt[i + 1] / region_ray(k);
    if (t.omega_dt[i] > cap) t.omega_dt[i] = round_down6(cap);
  }
  return t;
}

}  // namespace granular::engine
