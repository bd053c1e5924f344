// The shared observation layout and the action low-pass filter.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

#include "observation/observation.hpp"

namespace ht = airhockey::observation;

TEST(Observation, AssembleFillsEveryBlockInOrder) {
  ht::ObservationInputs in;
  in.puck_pose = {0.1, -0.2, 3.0 * M_PI};  // yaw is wrapped
  in.puck_velocity = {1.0, -2.0, 5.0};
  for (std::size_t i = 0; i < 7; ++i) {
    in.q[i] = 0.1 * static_cast<double>(i + 1);
    in.qd[i] = -0.01 * static_cast<double>(i + 1);
    in.previous_action[i] = 100.0 + static_cast<double>(i);
  }
  in.mallet_position = {-0.8, 0.05, 0.0645};
  in.mallet_velocity = {0.3, 0.4, 0.01};
  const ht::Observation o = ht::assemble_observation(in);
  ASSERT_EQ(o.size(), 33u);
  EXPECT_DOUBLE_EQ(o[0], 0.1);
  EXPECT_DOUBLE_EQ(o[1], -0.2);
  EXPECT_NEAR(o[2], M_PI, 1e-12);
  EXPECT_DOUBLE_EQ(o[3], 1.0);
  EXPECT_DOUBLE_EQ(o[4], -2.0);
  EXPECT_DOUBLE_EQ(o[5], 5.0);
  for (std::size_t i = 0; i < 7; ++i) {
    EXPECT_DOUBLE_EQ(o[6 + i], in.q[i]);
    EXPECT_DOUBLE_EQ(o[13 + i], in.qd[i]);
    EXPECT_DOUBLE_EQ(o[26 + i], in.previous_action[i]);
  }
  EXPECT_DOUBLE_EQ(o[20], 0.1 - -0.8);
  EXPECT_DOUBLE_EQ(o[21], -0.2 - 0.05);
  EXPECT_DOUBLE_EQ(o[22], ht::kPuckPointZ - 0.0645);
  EXPECT_DOUBLE_EQ(o[23], 1.0 - 0.3);
  EXPECT_DOUBLE_EQ(o[24], -2.0 - 0.4);
  EXPECT_DOUBLE_EQ(o[25], -0.01);
  EXPECT_NEAR(ht::wrap_angle(-M_PI), M_PI, 1e-12);
  EXPECT_NEAR(ht::wrap_angle(7.0), 7.0 - 2.0 * M_PI, 1e-12);
}

TEST(ActionFilter, FollowsTheRecursionAndResets) {
  ht::ActionFilter f(0.3);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(-3.0, 3.0);
  ht::ActionVector expected{};
  for (int k = 0; k < 1000; ++k) {
    ht::ActionVector a{};
    for (auto& v : a) v = uni(rng);
    for (std::size_t i = 0; i < ht::kActionSize; ++i) expected[i] = 0.3 * a[i] + 0.7 * expected[i];
    const ht::ActionVector& u = f.apply(a);
    for (std::size_t i = 0; i < ht::kActionSize; ++i) ASSERT_NEAR(u[i], expected[i], 1e-12) << "step " << k;
  }
  f.reset();
  for (double v : f.state()) EXPECT_EQ(v, 0.0);
  // A constant input converges to itself; ratio 1 is no filtering.
  ht::ActionVector c{};
  c.fill(1.5);
  for (int k = 0; k < 200; ++k) f.apply(c);
  for (double v : f.state()) EXPECT_NEAR(v, 1.5, 1e-9);
  ht::ActionFilter none(1.0);
  EXPECT_EQ(none.apply(c), c);
}

TEST(ActionFilter, RefusesARatioOutsideZeroOne) {
  EXPECT_THROW(ht::ActionFilter(0.0), std::invalid_argument);
  EXPECT_THROW(ht::ActionFilter(1.01), std::invalid_argument);
  EXPECT_THROW(ht::ActionFilter(std::nan("")), std::invalid_argument);
}
