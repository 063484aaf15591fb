// Analysis functions against hand-derived values.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

#include "granular/scenes/analysis.hpp"

using namespace granular::scenes;

namespace {
constexpr double kDeg = 180.0 / std::numbers::pi;

// Devroye's exact sampler for the zeta distribution P(N) ~ N^-a, N >= 1
// (Non-Uniform Random Variate Generation, 1986, X.6.1).
std::vector<double> zeta_sample(double a, std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const double b = std::pow(2.0, a - 1.0);
  std::vector<double> out;
  while (out.size() < n) {
    const double u = 1.0 - U(rng), v = U(rng);
    const double x = std::floor(std::pow(u, -1.0 / (a - 1.0)));
    if (!(x < 1e15)) continue;
    const double t = std::pow(1.0 + 1.0 / x, a - 1.0);
    if (v * x * (t - 1.0) / (b - 1.0) <= t / b) out.push_back(x);
  }
  return out;
}
}  // namespace

TEST(Shape, CheckValuesOfPhysicsMd) {
  // physics.md quotes four digits; 5e-5 covers the rounding.
  EXPECT_NEAR(shape_value(4.0), 0.2164, 5e-5);
  EXPECT_NEAR(shape_value(8.0), 0.2489, 5e-5);
  EXPECT_NEAR(shape_value(12.0), 0.2109, 5e-5);
  EXPECT_NEAR(shape_value(24.0), 0.1113, 5e-5);
  EXPECT_NEAR(shape_value(kShapeRatioMax), kShapeMax, 1e-12);
  EXPECT_NEAR(kShapeRatioMax, 2.0 / (1.0 / std::numbers::sqrt2 - 0.5), 1e-12);
}

TEST(Shape, InverseOnBothBranches) {
  for (double x : {3.0, 4.0, 6.0, 9.0}) EXPECT_NEAR(ratio_from_shape(shape_value(x), false), x, 1e-9);
  for (double x : {10.0, 12.0, 24.0, 60.0}) EXPECT_NEAR(ratio_from_shape(shape_value(x), true), x, 1e-8);
}

TEST(Shape, FixedMassDensityKeepsTheReferenceMass) {
  // L/r = 4: 4 pi (L/4)^2 + pi (L/sqrt2 - L/4)^2 by hand.
  const double L = 3.0;
  const double by_hand = std::numbers::pi * (4 * 0.5625 + std::pow(L / std::numbers::sqrt2 - 0.75, 2));
  EXPECT_NEAR(composite_mass(L, 4.0, 1.0), by_hand, 1e-12);
  for (double x : {3.0, 9.657, 20.0})
    EXPECT_NEAR(composite_mass(L, x, fixed_mass_density_factor(x)), composite_mass(L, 4.0, 1.0), 1e-12);
}

TEST(Drum, ThetaOfKnownCentresOfMass) {
  EXPECT_NEAR(drum_theta(0.0, -5.0, 0.0, 0.0), 0.0, 1e-15);
  // Centre of mass shifted towards -x: positive (the side a clockwise drum lifts).
  EXPECT_NEAR(drum_theta(-1.0, -1.0, 0.0, 0.0) * kDeg, 45.0, 1e-12);
  EXPECT_NEAR(drum_theta(1.0, -1.0, 0.0, 0.0) * kDeg, -45.0, 1e-12);
  // Offset drum centre and 20 degrees: com = c + d (-sin th, -cos th).
  const double th = 20.0 / kDeg;
  EXPECT_NEAR(drum_theta(3.0 - 7.0 * std::sin(th), 2.0 - 7.0 * std::cos(th), 3.0, 2.0), th, 1e-12);
}

TEST(Drum, SurfaceLayerOfATiltedBlock) {
  // A block of grains on a square grid (spacing 1), 10 wide and 5 deep, tilted by 25
  // degrees so its top rises towards -x, seen from the drum centre at the origin.
  const double th = 25.0 / kDeg;
  std::vector<double> x, y;
  std::vector<int> row;
  for (int j = 0; j < 5; ++j)
    for (int i = -5; i < 5; ++i) {
      // In the surface frame: xr = i, yr = -10 + j. Rotate clockwise by th back to the lab.
      const double xr = i, yr = -10.0 + j;
      x.push_back(std::cos(th) * xr + std::sin(th) * yr);
      y.push_back(-std::sin(th) * xr + std::cos(th) * yr);
      row.push_back(j);
    }
  // Columns 2 wide, depth 1.5: the top two rows (j = 4, 3) are the surface layer.
  const auto layer = surface_layer(x, y, 0.0, 0.0, th, 2.0, 1.5);
  ASSERT_EQ(layer.size(), 20u);
  for (auto i : layer) EXPECT_GE(row[i], 3);
}

TEST(Heap, SlopeOfATriangularProfile) {
  // Symmetric triangle of 30 degrees, height 20, with a flat tip and a foot on the base:
  // the excluded 20 % at each end removes both, and the fits are exact.
  HeapProfile p;
  const double t = std::tan(30.0 / kDeg);
  for (double x = -60; x <= 60; x += 1.0) {
    p.x.push_back(x);
    p.h.push_back(std::clamp(20.0 - std::fabs(x) * t, 0.0, 18.5));
  }
  const auto f = heap_slope(p);
  ASSERT_TRUE(f.ok) << f.reason;
  EXPECT_NEAR(f.phi_deg, 30.0, 1e-9);
  EXPECT_NEAR(f.left_deg, 30.0, 1e-9);
  EXPECT_NEAR(f.right_deg, 30.0, 1e-9);
  EXPECT_LT(f.phi_err_deg, 1e-6);
}

TEST(Heap, AsymmetricFlanksFromDisks) {
  // Disks of radius 0.5 stacked along a 20 degree left flank and a 35 degree right flank:
  // the profile of their tops follows the flanks to within the disk curvature, so the
  // fitted angles are within 1 degree.
  std::vector<double> x, y, r;
  const double tl = std::tan(20.0 / kDeg), tr = std::tan(35.0 / kDeg);
  for (double xx = -60; xx <= 0; xx += 0.25) x.push_back(xx), y.push_back(1.0 + (60 + xx) * tl - 0.5), r.push_back(0.5);
  const double top = 1.0 + 60 * tl;
  for (double xx = 0.25; xx <= top / tr; xx += 0.25) x.push_back(xx), y.push_back(top - xx * tr - 0.5), r.push_back(0.5);
  const auto p = heap_profile(x, y, r, -70, 70, 1.0, 1.0);
  const auto f = heap_slope(p);
  ASSERT_TRUE(f.ok) << f.reason;
  EXPECT_NEAR(f.left_deg, 20.0, 1.0);
  EXPECT_NEAR(f.right_deg, 35.0, 1.0);
  EXPECT_NEAR(f.phi_deg, 27.5, 1.0);
}

TEST(Heap, EmptyPlaneIsNotOk) {
  HeapProfile p;
  p.x = {0, 1, 2};
  p.h = {0, 0, 0};
  EXPECT_FALSE(heap_slope(p).ok);
}

TEST(Avalanche, QuietIntervalsSplitASyntheticLossSequence) {
  // Three known avalanches with quiet = 1: {0, 0.5, 0.5, 1.5} (4 grains; the gap of exactly
  // quiet at 0.5 -> 1.5 does not split), {3.0, 3.2} (gap 1.5 > 1), {10} (a lone grain).
  struct Loss {
    double t, m;
  };
  const std::vector<Loss> losses = {{0.0, 1.0}, {0.5, 2.0}, {0.5, 1.0}, {1.5, 0.5},
                                    {3.0, 1.0}, {3.2, 3.0}, {10.0, 2.5}};
  AvalancheDetector d;
  d.quiet = 1.0;
  std::vector<Avalanche> got;
  std::size_t next = 0;
  // Drive it as the heap does: losses at their check, then a poll (checks every 0.1).
  for (int step = 0; step <= 120; ++step) {
    const double t = 0.1 * step;
    for (; next < losses.size() && losses[next].t <= t + 1e-9; ++next)
      if (auto a = d.loss(losses[next].t, losses[next].m)) got.push_back(*a);
    if (auto a = d.poll(t)) got.push_back(*a);
  }
  if (auto a = d.flush(); a) got.push_back(*a);
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0].grains, 4);
  EXPECT_DOUBLE_EQ(got[0].mass, 4.5);
  EXPECT_DOUBLE_EQ(got[0].start, 0.0);
  EXPECT_DOUBLE_EQ(got[0].end, 1.5);
  EXPECT_EQ(got[1].grains, 2);
  EXPECT_DOUBLE_EQ(got[1].mass, 4.0);
  EXPECT_DOUBLE_EQ(got[1].start, 3.0);
  EXPECT_DOUBLE_EQ(got[1].end, 3.2);
  EXPECT_EQ(got[2].grains, 1);
  EXPECT_DOUBLE_EQ(got[2].start, 10.0);
  // The lone grain was closed by the quiet interval before the end, not by flush().
  EXPECT_FALSE(d.open);

  // Without polling, losses alone split the same way; flush() closes the last one.
  AvalancheDetector e;
  e.quiet = 1.0;
  std::vector<std::int64_t> sizes;
  for (const auto& l : losses)
    if (auto a = e.loss(l.t, l.m); a) sizes.push_back(a->grains);
  if (auto a = e.flush(); a) sizes.push_back(a->grains);
  EXPECT_EQ(sizes, (std::vector<std::int64_t>{4, 2, 1}));
  EXPECT_FALSE(e.flush().has_value());
}

TEST(PowerLaw, MaximumLikelihoodRecoversTheExponent) {
  for (double a : {1.4, 2.5}) {
    const auto s = zeta_sample(a, 4000, 7);
    const auto f = fit_power_law_mle(s, 1.0);
    ASSERT_TRUE(f.ok) << f.reason;
    // Error from the Fisher information, ~ (a-1)/sqrt(n); 4 sigma keeps a fixed seed safe.
    EXPECT_NEAR(f.exponent, -a, 4 * f.error) << "a = " << a;
    EXPECT_GT(f.error, 0.0);
    EXPECT_LT(f.error, 0.05);
  }
}

TEST(PowerLaw, MaximumLikelihoodFindsACutOff) {
  // Pure power law above 5, uniform junk 1..4 below: the KS choice of x_min lands at or
  // above 5 and the exponent comes back.
  auto s = zeta_sample(2.2, 6000, 11);
  std::vector<double> tail;
  for (double v : s)
    if (v >= 5) tail.push_back(v);
  std::mt19937_64 rng(3);
  for (int i = 0; i < 2000; ++i) tail.push_back(1.0 + static_cast<double>(rng() % 4));
  const auto f = fit_power_law_mle(tail);
  ASSERT_TRUE(f.ok) << f.reason;
  EXPECT_GE(f.x_min, 5.0);
  EXPECT_NEAR(f.exponent, -2.2, 4 * f.error + 0.02);
}

TEST(PowerLaw, LeastSquaresOnLogBinsRecoversTheExponent) {
  const auto s = zeta_sample(2.0, 20000, 5);
  const auto f = fit_power_law_lsq(s, 5);
  ASSERT_TRUE(f.ok) << f.reason;
  // The sparse top bins scatter; with 2e4 samples the slope is within 0.15 (and 4 sigma).
  EXPECT_NEAR(f.exponent, -2.0, std::max(0.15, 4 * f.error));
  EXPECT_GT(f.error, 0.0);
}

// The pooled composite avalanches of the 3-seed quick run (docs/reproduction/
// protocol_quick_3seeds, fig. 5): 207 sizes whose log bins hold 80, 37, 26, 36, 13, 12, 2, 1.
// Unweighted, the two tail bins of 2 and 1 avalanches had a whole bin's say each and gave
// -2.06; weighted by count the slope follows the populated bins, -1.45 by hand (a weighted
// fit of the 8 points). The intercept is the line's own: it passes the weighted centre.
TEST(PowerLaw, LeastSquaresWeightsEachBinByItsCount) {
  std::vector<double> s;
  const std::pair<double, int> bins[] = {{1, 80}, {2, 37}, {3, 26}, {4, 36}, {7, 13}, {10, 12}, {16, 2}, {26, 1}};
  for (const auto& [size, n] : bins) s.insert(s.end(), n, size);
  const auto f = fit_power_law_lsq(s, 5);
  ASSERT_TRUE(f.ok) << f.reason;
  EXPECT_NEAR(f.exponent, -1.45, 0.01);
  double sw = 0, cx = 0, cy = 0;
  for (const auto& b : log_histogram(s, 5))
    if (b.count > 0) sw += b.count, cx += b.count * std::log10(b.centre), cy += b.count * std::log10(b.density);
  EXPECT_NEAR(f.log10_at_1 + f.exponent * cx / sw, cy / sw, 1e-12);
  // Unweighted, the same points give the old -2.06.
  std::vector<double> lx, ly;
  for (const auto& b : log_histogram(s, 5))
    if (b.count > 0) lx.push_back(std::log10(b.centre)), ly.push_back(std::log10(b.density));
  EXPECT_NEAR(fit_line(lx, ly).slope, -2.06, 0.01);
}

TEST(PowerLaw, LogHistogramCountsEverySample) {
  const std::vector<double> s = {1, 1, 2, 3, 9, 10, 11, 99, 100};
  const auto bins = log_histogram(s, 1);
  double total = 0;
  for (const auto& b : bins) total += b.count;
  EXPECT_EQ(total, 9.0);
  ASSERT_GE(bins.size(), 3u);
  EXPECT_EQ(bins[0].lo, 1.0);
  EXPECT_EQ(bins[0].hi, 10.0);
  EXPECT_EQ(bins[0].count, 5.0);
  EXPECT_NEAR(decades_spanned(s), 2.0, 1e-12);
}

TEST(Critical, RecoversThetaCAndMExactly) {
  // Theta = Theta_c + B Omega^(1/m), noise-free: the fit is exact.
  const double tc = 5.0, m = 1.25, B = 300.0;
  std::vector<double> om = {0.001, 0.002, 0.004, 0.008, 0.016, 0.032}, th, err(6, 0.1);
  for (double o : om) th.push_back(tc + B * std::pow(o, 1.0 / m));
  const auto f = fit_critical(om, th, err);
  ASSERT_TRUE(f.ok) << f.reason;
  EXPECT_NEAR(f.theta_c, tc, 1e-5);
  EXPECT_NEAR(f.m, m, 1e-5);
  EXPECT_NEAR(f.amplitude, B, 1e-2);
}

TEST(Critical, NoisyDataGiveErrorsThatCoverTheTruth) {
  const double tc = 10.0, m = 0.5, B = 200.0;
  std::vector<double> om, th, err;
  std::mt19937_64 rng(2);
  std::normal_distribution<double> noise(0.0, 0.3);
  for (double o = 0.002; o < 0.1; o *= 1.5) {
    om.push_back(o);
    th.push_back(tc + B * std::pow(o, 1.0 / m) + noise(rng));
    err.push_back(0.3);
  }
  const auto f = fit_critical(om, th, err);
  ASSERT_TRUE(f.ok) << f.reason;
  EXPECT_GT(f.m_err, 0.0);
  EXPECT_GT(f.theta_c_err, 0.0);
  EXPECT_NEAR(f.m, m, 4 * f.m_err);
  EXPECT_NEAR(f.theta_c, tc, 4 * f.theta_c_err);
}

TEST(Stats, LineAndMean) {
  const std::vector<double> x = {0, 1, 2, 3}, y = {1, 3, 5, 7};
  const auto L = fit_line(x, y);
  EXPECT_NEAR(L.slope, 2.0, 1e-14);
  EXPECT_NEAR(L.intercept, 1.0, 1e-14);
  const auto m = mean_sd(y);
  EXPECT_NEAR(m.mean, 4.0, 1e-14);
  EXPECT_NEAR(m.sd, std::sqrt(20.0 / 3.0), 1e-14);
}
