// libFuzzer harness of the link's sample checks (apps/dds/sample_check.hpp): any bytes as a stream
// of commands, feedback and state samples from up to four writers. Besides crashes and sanitizer
// reports it checks the checks' contract: an accepted sample is finite and within the limits, and
// comes from the writer the session bound first.
//   scripts/fuzz.sh [SECONDS]
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "dds/sample_check.hpp"

namespace {
template <typename T>
bool take(const std::uint8_t*& p, std::size_t& left, T& out) {
  if (left < sizeof(T)) return false;
  std::memcpy(&out, p, sizeof(T));
  p += sizeof(T);
  left -= sizeof(T);
  return true;
}
void require(bool ok) {
  if (!ok) std::abort();
}
/// A C bool as the CDR decoder leaves it (0 or 1), from whatever bytes the input put there; read
/// through unsigned char, since loading a bool that holds another value is undefined.
void fix_bool(bool& b) {
  unsigned char raw = 0;
  std::memcpy(&raw, &b, 1);
  b = (raw & 1u) != 0;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace imavm::dds;
  CommandCheck commands;
  FeedbackCheck feedback;
  StateCheck state;
  const SampleLimits lim;
  std::uint64_t bound_command = 0, bound_feedback = 0;
  bool have_command = false, have_feedback = false;
  const std::uint8_t* p = data;
  std::size_t left = size;
  std::uint8_t tag = 0;
  while (take(p, left, tag)) {
    const std::uint64_t writer = tag >> 6;  // four writers
    switch (tag % 3) {
      case 0: {
        imavm_msgs_OperatorCommand c{};
        if (!take(p, left, c)) return 0;
        fix_bool(c.stop);
        if (commands.check(c, writer) == Reject::none) {
          require(std::isfinite(c.stamp) && std::isfinite(c.rtt) && c.rtt >= 0 && c.rtt <= lim.max_rtt);
          require(std::hypot(c.v_s[0], c.v_s[1]) <= lim.max_speed);
          require(!have_command || writer == bound_command);
          have_command = true;
          bound_command = writer;
        }
        break;
      }
      case 1: {
        imavm_msgs_EnvironmentFeedback f{};
        if (!take(p, left, f)) return 0;
        if (feedback.check(f, writer) == Reject::none) {
          require(std::isfinite(f.F_final[0]) && std::isfinite(f.F_final[1]));
          require(std::hypot(f.F_final[0], f.F_final[1]) <= lim.max_force && (f.mode == 0 || f.mode == 1));
          require(!have_feedback || writer == bound_feedback);
          have_feedback = true;
          bound_feedback = writer;
        }
        break;
      }
      default: {
        imavm_msgs_FormationState s{};
        if (!take(p, left, s)) return 0;
        fix_bool(s.braking);
        fix_bool(s.finished);
        fix_bool(s.goal_reached);
        for (auto& r : s.robots) fix_bool(r.in_contact);
        if (state.check(s, writer) == Reject::none)
          require(s.robot_count >= 1 && s.robot_count <= imavm_msgs_MAX_ROBOTS);
        break;
      }
    }
  }
  return 0;
}
