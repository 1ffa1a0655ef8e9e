#pragma once
// Helpers for the core tests: Eigen comparisons, plus the scan fixtures.

#include <gtest/gtest.h>

#include "scan_fixtures.hpp"

#define EXPECT_EIGEN_NEAR(a, b, tol)                                                       \
  do {                                                                                     \
    const auto _a = (a).eval();                                                            \
    const auto _b = (b).eval();                                                            \
    EXPECT_LE((_a - _b).cwiseAbs().maxCoeff(), (tol)) << "a =\n" << _a << "\nb =\n" << _b; \
  } while (0)
