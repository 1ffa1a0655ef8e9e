#include "link.hpp"

#include <dds/dds.h>
#include <unistd.h>

#include <ctime>
#include <filesystem>

namespace imavm::dds {

double monotonic_now() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

namespace {

dds_entity_t check(dds_entity_t e, const char* what) {
  if (e < 0) throw LinkError(std::string("DDS: cannot create ") + what + ": " + dds_strretcode(e));
  return e;
}

struct Qos {
  dds_qos_t* q = dds_create_qos();
  ~Qos() { dds_delete_qos(q); }
};

/// Stream QoS: best effort, keep last 1, volatile.
void stream_qos(dds_qos_t* q) {
  dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
}
/// State QoS: reliable, keep last 1, transient local.
void state_qos(dds_qos_t* q) {
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
}
/// Heartbeat QoS: reliable, keep last 1, automatic liveliness with a 1 s lease.
void heartbeat_qos(dds_qos_t* q) {
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, DDS_SECS(1));
}

/// The check of each received topic (sample_check.hpp); heartbeats have none.
template <typename T>
struct CheckOf {
  using type = void;
};
template <>
struct CheckOf<imavm_msgs_OperatorCommand> {
  using type = CommandCheck;
};
template <>
struct CheckOf<imavm_msgs_EnvironmentFeedback> {
  using type = FeedbackCheck;
};
template <>
struct CheckOf<imavm_msgs_FormationState> {
  using type = StateCheck;
};

template <typename T>
struct Sink {
  Mailbox<T>* box;
  std::uint32_t skip_role;  ///< heartbeats: ignore our own role's
  bool filter_role;
  typename CheckOf<T>::type* check;  ///< every sample passes it before the mailbox
};

/// Drains the reader and keeps the last valid sample that passes the topic's check.
template <typename T>
void on_data(dds_entity_t reader, void* arg) {
  auto* sink = static_cast<Sink<T>*>(arg);
  const double now = monotonic_now();
  T sample{};
  void* buf[1] = {&sample};
  dds_sample_info_t info[1];
  T last{};
  bool have = false;
  while (dds_take(reader, buf, info, 1, 1) > 0) {
    if (!info[0].valid_data) continue;
    if constexpr (std::is_same_v<T, imavm_msgs_Heartbeat>) {
      if (sink->filter_role && sample.role == sink->skip_role) continue;
    } else {
      if (sink->check && sink->check->check(sample, info[0].publication_handle) != Reject::none) continue;
    }
    last = sample;
    have = true;
  }
  if (have) sink->box->put(last, now);
}

}  // namespace

struct Link::Sinks {
  Sink<imavm_msgs_OperatorCommand> command;
  Sink<imavm_msgs_EnvironmentFeedback> feedback;
  Sink<imavm_msgs_FormationState> state;
  Sink<imavm_msgs_Heartbeat> heartbeat;
};

namespace {
/// The participant QoS of DDS Security (OMG DDS Security 1.1, Cyclone's built-in plugins).
void security_qos(dds_qos_t* q, Role role, const std::string& dir) {
  namespace fs = std::filesystem;
  const std::string who = role == Role::master ? "master" : "slave";
  const std::string files[] = {dir + "/ca_cert.pem", dir + "/" + who + "_cert.pem",
                               dir + "/" + who + "_key.pem", dir + "/governance.p7s",
                               dir + "/permissions.p7s"};
  for (const auto& f : files)
    if (!fs::is_regular_file(f))
      throw LinkError("--security " + dir + ": " + f + " is missing (make it with scripts/make_security.sh " +
                      dir + ")");
  const std::string lib = IMAVM_DDS_SECURITY_LIBDIR;
  auto file = [](const std::string& f) { return "file:" + fs::absolute(f).string(); };
  dds_qset_prop(q, "dds.sec.auth.library.path", (lib + "/libdds_security_auth.so").c_str());
  dds_qset_prop(q, "dds.sec.auth.library.init", "init_authentication");
  dds_qset_prop(q, "dds.sec.auth.library.finalize", "finalize_authentication");
  dds_qset_prop(q, "dds.sec.auth.identity_ca", file(files[0]).c_str());
  dds_qset_prop(q, "dds.sec.auth.identity_certificate", file(files[1]).c_str());
  dds_qset_prop(q, "dds.sec.auth.private_key", file(files[2]).c_str());
  dds_qset_prop(q, "dds.sec.crypto.library.path", (lib + "/libdds_security_crypto.so").c_str());
  dds_qset_prop(q, "dds.sec.crypto.library.init", "init_crypto");
  dds_qset_prop(q, "dds.sec.crypto.library.finalize", "finalize_crypto");
  dds_qset_prop(q, "dds.sec.access.library.path", (lib + "/libdds_security_ac.so").c_str());
  dds_qset_prop(q, "dds.sec.access.library.init", "init_access_control");
  dds_qset_prop(q, "dds.sec.access.library.finalize", "finalize_access_control");
  dds_qset_prop(q, "dds.sec.access.permissions_ca", file(files[0]).c_str());
  dds_qset_prop(q, "dds.sec.access.governance", file(files[3]).c_str());
  dds_qset_prop(q, "dds.sec.access.permissions", file(files[4]).c_str());
}
}  // namespace

Link::Link(Role role, std::uint32_t domain, const std::string& security_dir)
    : role_(role), sinks_(std::make_unique<Sinks>()) {
  Qos pq;
  if (!security_dir.empty()) security_qos(pq.q, role, security_dir);
  participant_ =
      check(dds_create_participant(dds_domainid_t(domain), security_dir.empty() ? nullptr : pq.q, nullptr),
            security_dir.empty() ? "the participant"
                                 : "the secure participant (see Cyclone's log for the security plugins)");
  try {
    create_endpoints();
  } catch (...) {
    dds_delete(participant_);
    throw;
  }
}

void Link::create_endpoints() {
  const Role role = role_;
  const dds_entity_t t_cmd = check(dds_create_topic(participant_, &imavm_msgs_OperatorCommand_desc,
                                                    "imavm/operator_command", nullptr, nullptr),
                                   "topic imavm/operator_command");
  const dds_entity_t t_fb = check(dds_create_topic(participant_, &imavm_msgs_EnvironmentFeedback_desc,
                                                   "imavm/feedback", nullptr, nullptr),
                                  "topic imavm/feedback");
  const dds_entity_t t_state = check(dds_create_topic(participant_, &imavm_msgs_FormationState_desc,
                                                      "imavm/formation_state", nullptr, nullptr),
                                     "topic imavm/formation_state");
  const dds_entity_t t_hb =
      check(dds_create_topic(participant_, &imavm_msgs_Heartbeat_desc, "imavm/heartbeat", nullptr, nullptr),
            "topic imavm/heartbeat");
  Qos stream, state, hb;
  stream_qos(stream.q);
  state_qos(state.q);
  heartbeat_qos(hb.q);
  Sinks& sinks = *sinks_;
  auto reader = [&](dds_entity_t topic, const dds_qos_t* q, dds_on_data_available_fn fn, void* arg,
                    const char* what) {
    dds_listener_t* l = dds_create_listener(arg);
    dds_lset_data_available(l, fn);
    const dds_entity_t r = dds_create_reader(participant_, topic, q, l);
    dds_delete_listener(l);
    return check(r, what);
  };
  if (role == Role::master) {
    w_command_ = check(dds_create_writer(participant_, t_cmd, stream.q, nullptr), "the command writer");
    sinks.feedback = {&feedback_, 0, false, &feedback_check_};
    sinks.state = {&state_, 0, false, &state_check_};
    r_feedback_ = reader(t_fb, stream.q, on_data<imavm_msgs_EnvironmentFeedback>, &sinks.feedback,
                         "the feedback reader");
    r_state_ = reader(t_state, state.q, on_data<imavm_msgs_FormationState>, &sinks.state, "the state reader");
  } else {
    w_feedback_ = check(dds_create_writer(participant_, t_fb, stream.q, nullptr), "the feedback writer");
    w_state_ = check(dds_create_writer(participant_, t_state, state.q, nullptr), "the state writer");
    sinks.command = {&commands_, 0, false, &command_check_};
    r_command_ =
        reader(t_cmd, stream.q, on_data<imavm_msgs_OperatorCommand>, &sinks.command, "the command reader");
  }
  w_heartbeat_ = check(dds_create_writer(participant_, t_hb, hb.q, nullptr), "the heartbeat writer");
  sinks.heartbeat = {&peer_, std::uint32_t(role), true, nullptr};
  r_heartbeat_ = reader(t_hb, hb.q, on_data<imavm_msgs_Heartbeat>, &sinks.heartbeat, "the heartbeat reader");
}

Link::~Link() {
  if (participant_ > 0) dds_delete(participant_);  // stops the listeners before the sinks go
}

bool Link::send(const imavm_msgs_OperatorCommand& s) { return dds_write(w_command_, &s) == DDS_RETCODE_OK; }
bool Link::send(const imavm_msgs_EnvironmentFeedback& s) {
  return dds_write(w_feedback_, &s) == DDS_RETCODE_OK;
}
bool Link::send(const imavm_msgs_FormationState& s) { return dds_write(w_state_, &s) == DDS_RETCODE_OK; }

bool Link::heartbeat(bool ready) {
  imavm_msgs_Heartbeat h{};
  h.role = std::uint32_t(role_);
  h.count = beats_++;
  h.pid = std::int32_t(getpid());
  h.ready = ready;
  return dds_write(w_heartbeat_, &h) == DDS_RETCODE_OK;
}

int Link::matched_readers() const {
  dds_publication_matched_status_t st{};
  const dds_entity_t w = role_ == Role::master ? w_command_ : w_feedback_;
  if (dds_get_publication_matched_status(w, &st) != DDS_RETCODE_OK) return 0;
  return int(st.current_count);
}

}  // namespace imavm::dds
