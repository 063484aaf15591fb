// Cell list (Verlet list with skin) against the brute-force O(N^2) reference.
#include <gtest/gtest.h>

#include <random>

#include "granular/engine/neighbor.hpp"

using namespace granular::engine;

namespace {

struct Config {
  std::vector<double> x, y, r, wx, wy, wr;
};

// Random polydisperse disks (radii uniform in [r_min, 10 r_min]: size ratio 10) at packing
// fraction ~0.6 in a square, plus wall spheres of both small and large radius.
Config random_config(std::uint64_t seed, int n, int nw, double ratio) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  Config c;
  double area = 0.0;
  for (int i = 0; i < n; ++i) {
    const double rr = 0.1 * (1.0 + (ratio - 1.0) * U(rng) * U(rng));  // skewed: many small, few big
    c.r.push_back(rr);
    area += 3.14159 * rr * rr;
  }
  const double side = std::sqrt(area / 0.6);
  for (int i = 0; i < n; ++i) {
    c.x.push_back(side * U(rng));
    c.y.push_back(side * U(rng));
  }
  for (int w = 0; w < nw; ++w) {
    c.wx.push_back(side * U(rng));
    c.wy.push_back(side * U(rng));
    c.wr.push_back(w % 3 == 0 ? 0.1 * ratio * 2.0 : 0.15);
  }
  return c;
}

class CellVsBrute : public ::testing::TestWithParam<std::tuple<std::uint64_t, double, int>> {};

TEST_P(CellVsBrute, SameContactSet) {
  const auto [seed, skin, threads] = GetParam();
  const Config c = random_config(seed, 1500, 60, 10.0);
  const NeighborInput in{c.x, c.y, c.r, c.wx, c.wy, c.wr, skin, threads};
  NeighborList list;
  NeighborScratch scratch;
  build_neighbor_list(in, list, scratch);
  const auto brute = brute_force_pairs(in);
  const auto cell = list_pairs(in, list, false);
  ASSERT_GT(brute.size(), 1000u);  // a dense configuration, so the comparison has teeth
  EXPECT_EQ(cell, brute);
  NeighborInput touch = in;
  touch.skin = 0.0;
  EXPECT_EQ(list_pairs(in, list, true), brute_force_pairs(touch));
  // Rows sorted by partner (canonical order), walls after grains, transpose consistent.
  for (std::uint32_t i = 0; i < list.n; ++i) {
    for (auto k = list.row_start[i] + 1; k < list.row_start[i + 1]; ++k)
      EXPECT_LT(list.partner[k - 1], list.partner[k]);
    for (auto k = list.row_start[i]; k < list.row_wall[i]; ++k) EXPECT_LT(list.partner[k], list.n);
    for (auto k = list.row_wall[i]; k < list.row_start[i + 1]; ++k) EXPECT_GE(list.partner[k], list.n);
  }
  std::size_t col_total = 0;
  for (std::uint32_t j = 0; j < list.n; ++j)
    for (auto c2 = list.col_start[j]; c2 < list.col_start[j + 1]; ++c2) {
      EXPECT_EQ(list.partner[list.col_entry[c2]], j);
      ++col_total;
    }
  std::size_t grain_grain = 0;
  for (std::uint32_t i = 0; i < list.n; ++i) grain_grain += list.row_wall[i] - list.row_start[i];
  EXPECT_EQ(col_total, grain_grain);
}

INSTANTIATE_TEST_SUITE_P(Random, CellVsBrute,
                         ::testing::Combine(::testing::Values(1u, 2u, 3u), ::testing::Values(0.0, 0.05),
                                            ::testing::Values(1, 2)));

TEST(CellList, EscapedSphereAndHugeWallDoNotBreakTheSearch) {
  // One sphere far away (robust grid bounds clamp it to a border cell) and one wall sphere
  // 100x larger than the grains (registered in every cell it reaches).
  Config c = random_config(7, 400, 5, 10.0);
  c.x[17] = 1e7;
  c.wx.push_back(5.0);
  c.wy.push_back(-100.0);
  c.wr.push_back(101.0);
  const NeighborInput in{c.x, c.y, c.r, c.wx, c.wy, c.wr, 0.02, 1};
  NeighborList list;
  NeighborScratch scratch;
  build_neighbor_list(in, list, scratch);
  EXPECT_EQ(list_pairs(in, list, false), brute_force_pairs(in));
}

TEST(CellList, ListIsTheSameForEveryThreadCount) {
  const Config c = random_config(11, 3000, 10, 10.0);
  NeighborList a, b;
  NeighborScratch sa, sb;
  build_neighbor_list({c.x, c.y, c.r, c.wx, c.wy, c.wr, 0.03, 1}, a, sa);
  build_neighbor_list({c.x, c.y, c.r, c.wx, c.wy, c.wr, 0.03, 2}, b, sb);
  EXPECT_EQ(a.partner, b.partner);
  EXPECT_EQ(a.row_start, b.row_start);
}

}  // namespace
