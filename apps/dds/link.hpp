#pragma once
/// @file link.hpp
/// The Cyclone DDS transport between imavm_master and imavm_slave: one participant per process,
/// four topics (imavm_link.idl) with the QoS below, and a mailbox per subscribed topic filled by a
/// DDS listener that stamps each sample's arrival on CLOCK_MONOTONIC (so the round trip can be
/// measured without the one-period wait of the 1 kHz loop that polls it).
///
/// | topic                  | writer | QoS                                             | rate   |
/// |------------------------|--------|-------------------------------------------------|--------|
/// | imavm/operator_command | master | best effort, keep last 1, volatile               | 1 kHz  |
/// | imavm/feedback         | slave  | best effort, keep last 1, volatile               | 1 kHz  |
/// | imavm/formation_state  | slave  | reliable, keep last 1, transient local           | 20 Hz  |
/// | imavm/heartbeat        | both   | reliable, keep last 1, automatic liveliness 1 s  | 10 Hz  |
///
/// Commands and feedback are streams whose latest sample supersedes the others: a retransmitted
/// command would arrive after a newer one, so best effort is the right trade. The feedback's
/// content changes at the 20 Hz control rate but is sent every physics tick, so a lost datagram
/// delays a force update by one tick rather than a control period. The state is the
/// record of the run (and the master's leader estimate); it must arrive, and a late joiner (a
/// monitor) gets the last one. The watchdog works on command arrivals, not on DDS liveliness, so it
/// also trips when the master is alive but its loop stalled.
///
/// Every command, feedback and state sample is checked as it arrives (sample_check.hpp): a
/// non-finite or out-of-range sample, one whose seq or stamp goes back, or one from a writer other
/// than the session's first is dropped and counted, and never reaches the mailbox.

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

#include "imavm/error.hpp"
#include "imavm_link.h"
#include "sample_check.hpp"

namespace imavm::dds {

/// CLOCK_MONOTONIC [s].
double monotonic_now();

/// The latest sample of a topic and its arrival time. put() runs on the DDS listener thread,
/// take() on the control loop; neither allocates.
template <typename T>
class Mailbox {
 public:
  void put(const T& sample, double arrival) {
    std::lock_guard<std::mutex> lock(m_);
    sample_ = sample;
    arrival_ = arrival;
    ++count_;
  }
  /// Copies the latest sample if one arrived since the last take(); `arrival` gets its time.
  bool take(T& out, double* arrival = nullptr) {
    std::lock_guard<std::mutex> lock(m_);
    if (count_ == taken_) return false;
    out = sample_;
    if (arrival) *arrival = arrival_;
    taken_ = count_;
    return true;
  }
  std::uint64_t count() const {
    std::lock_guard<std::mutex> lock(m_);
    return count_;
  }
  double last_arrival() const {
    std::lock_guard<std::mutex> lock(m_);
    return count_ ? arrival_ : -1.0;
  }

 private:
  mutable std::mutex m_;
  T sample_{};
  double arrival_ = -1.0;
  std::uint64_t count_ = 0, taken_ = 0;
};

/// A DDS failure (participant, topic, reader or writer creation), with Cyclone's message.
class LinkError : public Error {
 public:
  explicit LinkError(const std::string& what) : Error(what) {}
};

enum class Role : std::uint32_t { master = 0, slave = 1 };

class Link {
 public:
  /// Joins `domain` in `role`. With `security_dir` (made by scripts/make_security.sh) the
  /// participant uses Cyclone's DDS Security plugins: it authenticates with DIR/ROLE_cert.pem and
  /// ROLE_key.pem against DIR/ca_cert.pem and is held to DIR/governance.p7s and permissions.p7s,
  /// so only an authenticated master can command and every sample is encrypted. Throws LinkError
  /// (a missing file, a plugin that cannot be loaded, a certificate the CA did not sign).
  Link(Role role, std::uint32_t domain, const std::string& security_dir = "");
  ~Link();
  Link(const Link&) = delete;
  Link& operator=(const Link&) = delete;

  // writes: false when DDS refused the sample (the caller counts it)
  bool send(const imavm_msgs_OperatorCommand& s);      ///< master
  bool send(const imavm_msgs_EnvironmentFeedback& s);  ///< slave
  bool send(const imavm_msgs_FormationState& s);       ///< slave
  bool heartbeat(bool ready);

  Mailbox<imavm_msgs_OperatorCommand>& commands() { return commands_; }      ///< slave
  Mailbox<imavm_msgs_EnvironmentFeedback>& feedback() { return feedback_; }  ///< master
  Mailbox<imavm_msgs_FormationState>& state() { return state_; }             ///< master
  Mailbox<imavm_msgs_Heartbeat>& peer() { return peer_; }                    ///< both: the other role's

  /// Number of matched remote readers of this process's main writer (command or feedback).
  int matched_readers() const;

  /// The checks every received sample passed or failed (sample_check.hpp), with their counts.
  const CommandCheck& command_check() const { return command_check_; }     ///< slave
  const FeedbackCheck& feedback_check() const { return feedback_check_; }  ///< master
  const StateCheck& state_check() const { return state_check_; }           ///< master

 private:
  struct Sinks;
  void create_endpoints();
  Role role_;
  std::unique_ptr<Sinks> sinks_;
  std::int32_t participant_ = 0;
  std::int32_t w_command_ = 0, w_feedback_ = 0, w_state_ = 0, w_heartbeat_ = 0;
  std::int32_t r_command_ = 0, r_feedback_ = 0, r_state_ = 0, r_heartbeat_ = 0;
  std::uint64_t beats_ = 0;
  Mailbox<imavm_msgs_OperatorCommand> commands_;
  Mailbox<imavm_msgs_EnvironmentFeedback> feedback_;
  Mailbox<imavm_msgs_FormationState> state_;
  Mailbox<imavm_msgs_Heartbeat> peer_;
  CommandCheck command_check_;
  FeedbackCheck feedback_check_;
  StateCheck state_check_;
};

}  // namespace imavm::dds
