#pragma once
// Helpers for the core tests: Eigen comparisons, plus the scan fixtures.

#include <gtest/gtest.h>

#include "scan_fixtures.hpp"

namespace imavm::test {
inline constexpr double kDt = 0.05;                             ///< the formation loop's period [s]
inline constexpr double kHalfLength = 0.25, kHalfWidth = 0.20;  ///< the URDF footprint's half extents [m]
}  // namespace imavm::test

#define EXPECT_EIGEN_NEAR(a, b, tol)                                                       \
  do {                                                                                     \
    const auto _a = (a).eval();                                                            \
    const auto _b = (b).eval();                                                            \
    EXPECT_LE((_a - _b).cwiseAbs().maxCoeff(), (tol)) << "a =\n" << _a << "\nb =\n" << _b; \
  } while (0)
