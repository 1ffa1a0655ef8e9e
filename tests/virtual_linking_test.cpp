#include "imavm/virtual_linking.hpp"

#include "test_util.hpp"

namespace imavm::test {
namespace {

PointBuffer<double> buffer(std::initializer_list<V2> pts, std::size_t cap = 1000) {
  PointBuffer<double> b(cap);
  for (const auto& p : pts) b.push(p);
  return b;
}

double max_spacing(const PointBuffer<double>& b) {
  double m = 0;
  for (std::size_t i = 0; i + 1 < b.size(); ++i) m = std::max(m, (b[i + 1] - b[i]).norm());
  return m;
}

TEST(VirtualLinking, ClosesAGapOf09WsafeAndKeeps11WsafeOpen) {
  VirtualLinkingParams<double> p;
  PointBuffer<double> out(1000);
  // 0.9 W_safe: closed with points no further apart than delta_res
  auto narrow = buffer({V2(0, 0), V2(0.9 * p.w_safe, 0)});
  ASSERT_EQ(link_points(narrow, false, p, out), Status::ok);
  EXPECT_GT(out.size(), 2u);
  EXPECT_LE(max_spacing(out), p.delta_res + 1e-12);
  for (std::size_t i = 0; i < out.size(); ++i) EXPECT_NEAR(out[i].y(), 0.0, 1e-15);  // on the segment
  // 1.1 W_safe: left open
  auto wide = buffer({V2(0, 0), V2(1.1 * p.w_safe, 0)});
  ASSERT_EQ(link_points(wide, false, p, out), Status::ok);
  EXPECT_EQ(out.size(), 2u);
}

TEST(VirtualLinking, InterpolationIsEquation14AndDoesNotDuplicateEndpoints) {
  VirtualLinkingParams<double> p;
  p.delta_res = 0.1;
  PointBuffer<double> out(100);
  auto b = buffer({V2(0, 0), V2(0.5, 0)});
  link_points(b, false, p, out);
  ASSERT_EQ(out.size(), 6u);  // p_j, 4 virtual points, p_{j+1}
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(out[std::size_t(k)].x(), 0.1 * k, 1e-12);
}

TEST(VirtualLinking, WrapsAroundAFullCircle) {
  VirtualLinkingParams<double> p;
  PointBuffer<double> out(1000);
  auto b = buffer({V2(1, 0), V2(0, 1), V2(-1, 0), V2(0.3, -0.1)});
  link_points(b, false, p, out);
  const std::size_t open = out.size();
  link_points(b, true, p, out);
  EXPECT_GT(out.size(), open);  // last -> first gap (0.71 m) closed only with wrap
}

TEST(VirtualLinking, ReportsTruncation) {
  VirtualLinkingParams<double> p;
  PointBuffer<double> out(5);
  auto b = buffer({V2(0, 0), V2(0.7, 0)});
  EXPECT_EQ(link_points(b, false, p, out), Status::truncated);
  EXPECT_EQ(out.size(), 5u);
}

TEST(VirtualLinking, ValidateRejectsResolutionAboveWsafe) {
  VirtualLinkingParams<double> p;
  p.delta_res = 2.0;
  EXPECT_THROW(p.validate(), Error);
}

}  // namespace
}  // namespace imavm::test
