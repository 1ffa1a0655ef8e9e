// Drives the installed library for a few steps: a leader heading at a wall must slow down and
// deflect, and the library version must match the headers.
#include <imavm/imavm.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

int main() {
  if (std::strcmp(imavm::library_version(), IMAVM_VERSION_STRING) != 0) {
    std::fprintf(stderr, "version mismatch: library %s, headers %s\n", imavm::library_version(),
                 IMAVM_VERSION_STRING);
    return 1;
  }
  imavm::LeaderController<double> leader{imavm::LeaderParams<double>{}};
  std::vector<double> ranges(360);
  const double pi = 3.14159265358979323846;
  for (std::size_t i = 0; i < ranges.size(); ++i) {  // a wall 0.9 m ahead, x = 0.9
    const double a = -pi + double(i) * 2.0 * pi / 360.0;
    const double c = std::cos(a);
    ranges[i] = c > 0.05 ? std::min(0.9 / c, 5.0) : 5.0;
  }
  imavm::LeaderInput<double> in;
  in.scan = {ranges.data(), ranges.size(), -pi, 2.0 * pi / 360.0, 5.0};
  in.v_cmd_B = {0.5, 0.0};
  imavm::LeaderOutput<double> out;
  for (int k = 0; k < 5; ++k) out = leader.step(in);
  std::printf("status=%s v_L=(%.3f, %.3f) mode=%d\n", imavm::to_string(out.status), out.v_L_W.x(),
              out.v_L_W.y(), static_cast<int>(out.mode));
  const bool ok = imavm::is_ok(out.status) && out.v_L_W.x() < 0.5 && std::abs(out.v_L_W.y()) > 1e-3;
  return ok ? 0 : 1;
}
