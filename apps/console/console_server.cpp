#include "console/console_server.hpp"

#include <civetweb.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <vector>

namespace imavm::console {

namespace {

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

bool is_loopback(const char* addr) {
  return std::strcmp(addr, "127.0.0.1") == 0 || std::strcmp(addr, "::1") == 0 ||
         std::strncmp(addr, "127.", 4) == 0 || std::strcmp(addr, "::ffff:127.0.0.1") == 0;
}

void send_text(mg_connection* c, int status, const char* mime, const std::string& body) {
  mg_printf(c,
            "HTTP/1.1 %d %s\r\nContent-Type: %s\r\nContent-Length: %zu\r\nCache-Control: no-store\r\n"
            "Connection: close\r\n\r\n",
            status, status == 200 ? "OK" : "Not Found", mime, body.size());
  mg_write(c, body.data(), body.size());
}

/// The queue's bound: 10 s of lines at 20 Hz; a page that falls further behind loses the oldest.
constexpr std::size_t kMaxQueued = 200;
/// Each queued line's reserved capacity: a row of 64 robots (about 8 kB) or a scan line of 1000
/// points and 300 links fits.
constexpr std::size_t kRowCapacity = 24576;

}  // namespace

ConsoleServer::ConsoleServer(const ConsoleOptions& opt) : opt_(opt) {
  namespace fs = std::filesystem;
  if (opt_.web_root.empty() || !fs::exists(fs::path(opt_.web_root) / "index.html"))
    throw ConsoleError("the console's page is not built: no index.html in '" + opt_.web_root +
                       "' (build the `imavm_web` target, or give IMAVM_WEB_DIR)");
  if (opt_.port < 0 || opt_.port > 65535)
    throw ConsoleError("--console-port " + std::to_string(opt_.port) + " is out of range (allowed: 0-65535)");
  mg_init_library(0);
  const std::string ports = (opt_.bind.find(':') != std::string::npos ? "[" + opt_.bind + "]" : opt_.bind) +
                            ":" + std::to_string(opt_.port);
  const char* options[] = {"document_root",
                           opt_.web_root.c_str(),
                           "listening_ports",
                           ports.c_str(),
                           "num_threads",
                           "8",
                           "enable_directory_listing",
                           "no",
                           "websocket_timeout_ms",
                           "3600000",
                           nullptr};
  mg_callbacks cb{};
  mg_init_data init{&cb, this, options};
  char text[256] = {0};
  unsigned code = 0;
  mg_error_data err{&code, text, sizeof text};
  ctx_ = mg_start2(&init, &err);
  if (!ctx_) {
    mg_exit_library();
    throw ConsoleError("cannot serve the console on " + ports + ": " +
                       (text[0] ? text : "civetweb failed to start") +
                       " (is the port in use? --console-port chooses another)");
  }
  mg_server_port sp[4];
  const int n = mg_get_server_ports(ctx_, 4, sp);
  port_ = n > 0 ? sp[0].port : opt_.port;
  mg_set_request_handler(ctx_, "/api/scene$", &ConsoleServer::on_scene, this);
  mg_set_request_handler(ctx_, "/api/info$", &ConsoleServer::on_info, this);
  mg_set_request_handler(ctx_, "/run/", &ConsoleServer::on_run_file, this);
  mg_set_websocket_handler(ctx_, "/ws$", &ConsoleServer::on_ws_connect, &ConsoleServer::on_ws_ready,
                           &ConsoleServer::on_ws_data, &ConsoleServer::on_ws_close, this);
  scan_line_.reserve(kRowCapacity);
  ring_.resize(kMaxQueued);
  for (std::string& r : ring_) r.reserve(kRowCapacity);
  sender_ = std::thread([this] { sender(); });
}

ConsoleServer::~ConsoleServer() {
  {
    std::lock_guard<std::mutex> l(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (sender_.joinable()) sender_.join();
  mg_stop(ctx_);
  mg_exit_library();
}

std::string ConsoleServer::url() const {
  const std::string host = opt_.bind == "0.0.0.0" || opt_.bind == "::" ? "127.0.0.1" : opt_.bind;
  return "http://" + (host.find(':') != std::string::npos ? "[" + host + "]" : host) + ":" +
         std::to_string(port_) + "/";
}

void ConsoleServer::set_scene(std::string json) {
  std::lock_guard<std::mutex> l(mu_);
  scene_ = std::move(json);
}

void ConsoleServer::set_header(std::string csv_header) {
  {
    std::lock_guard<std::mutex> l(mu_);
    header_ = std::move(csv_header);
    for (const auto& [c, info] : clients_) fresh_.insert(c);  // pages that came early get it now
  }
  cv_.notify_one();
}

void ConsoleServer::add_file(const std::string& name, const std::string& path) {
  std::lock_guard<std::mutex> l(mu_);
  files_[name] = path;
}

void ConsoleServer::publish(const std::string& csv_row) {
  {
    std::unique_lock<std::mutex> l(mu_, std::try_to_lock);
    if (!l.owns_lock()) {  // a page is connecting or the sender is taking lines: never wait
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    if (clients_.empty()) return;
    if (count_ == ring_.size()) {  // the oldest line goes
      head_ = (head_ + 1) % ring_.size();
      --count_;
      dropped_.fetch_add(1, std::memory_order_relaxed);
    }
    ring_[(head_ + count_) % ring_.size()].assign(csv_row);  // within the reserved capacity: no allocation
    ++count_;
  }
  cv_.notify_one();
}

void ConsoleServer::publish_scan(double t, const double* points, std::size_t n, const double* links,
                                 std::size_t m) {
  char b[40];
  std::string& s = scan_line_;
  s.clear();
  s.append(b, std::size_t(std::snprintf(b, sizeof b, "S %.3f %zu", t, n)));
  for (std::size_t i = 0; i < 2 * n; ++i)
    s.append(b, std::size_t(std::snprintf(b, sizeof b, " %.2f", points[i])));
  s.append(b, std::size_t(std::snprintf(b, sizeof b, " %zu", m)));
  for (std::size_t i = 0; i < 4 * m; ++i)
    s.append(b, std::size_t(std::snprintf(b, sizeof b, " %.2f", links[i])));
  publish(s);
}

void ConsoleServer::publish_end(const std::string& why) {
  {
    std::lock_guard<std::mutex> l(mu_);
    end_ = nlohmann::json{{"type", "end"}, {"why", why}}.dump();
  }
  cv_.notify_one();
}

DriveInput ConsoleServer::drive() const {
  std::lock_guard<std::mutex> l(mu_);
  DriveInput d;
  if (drive_ns_ == 0) return d;
  d.any = true;
  d.v_long = drive_long_;
  d.v_lat = drive_lat_;
  d.age_s = double(now_ns() - drive_ns_) * 1e-9;
  return d;
}

int ConsoleServer::on_scene(mg_connection* c, void* self) {
  auto* s = static_cast<ConsoleServer*>(self);
  std::string body;
  {
    std::lock_guard<std::mutex> l(s->mu_);
    body = s->scene_;
  }
  send_text(c, 200, "application/json", body);
  return 200;
}

int ConsoleServer::on_info(mg_connection* c, void* self) {
  auto* s = static_cast<ConsoleServer*>(self);
  nlohmann::json files = nlohmann::json::array();
  {
    std::lock_guard<std::mutex> l(s->mu_);
    for (const auto& [name, path] : s->files_) files.push_back(name);
  }
  send_text(c, 200, "application/json", nlohmann::json{{"live", s->opt_.live}, {"files", files}}.dump());
  return 200;
}

int ConsoleServer::on_run_file(mg_connection* c, void* self) {
  auto* s = static_cast<ConsoleServer*>(self);
  const mg_request_info* ri = mg_get_request_info(c);
  const std::string uri = ri->local_uri ? ri->local_uri : "";
  const std::string name = uri.size() > 5 ? uri.substr(5) : "";
  std::string path;
  {
    std::lock_guard<std::mutex> l(s->mu_);
    const auto it = s->files_.find(name);
    if (it != s->files_.end()) path = it->second;
  }
  if (path.empty()) {
    send_text(c, 404, "text/plain", "no run file '" + name + "'\n");
    return 404;
  }
  mg_send_mime_file(c, path.c_str(),
                    name.size() > 4 && name.substr(name.size() - 4) == ".csv" ? "text/csv" : nullptr);
  return 200;
}

int ConsoleServer::on_ws_connect(const mg_connection*, void* self) {
  return static_cast<ConsoleServer*>(self)->opt_.live ? 0 : 1;  // a replay streams nothing
}

void ConsoleServer::on_ws_ready(mg_connection* c, void* self) {
  auto* s = static_cast<ConsoleServer*>(self);
  const mg_request_info* ri = mg_get_request_info(c);
  {
    std::lock_guard<std::mutex> l(s->mu_);
    s->clients_[c].may_drive = s->opt_.drivable && is_loopback(ri->remote_addr);
    s->fresh_.insert(c);
  }
  s->cv_.notify_one();
}

void ConsoleServer::on_ws_close(const mg_connection* c, void* self) {
  auto* s = static_cast<ConsoleServer*>(self);
  std::lock_guard<std::mutex> send_lock(s->send_mu_);  // no write to a closing connection
  std::lock_guard<std::mutex> l(s->mu_);
  s->clients_.erase(const_cast<mg_connection*>(c));
  s->fresh_.erase(const_cast<mg_connection*>(c));
}

int ConsoleServer::on_ws_data(mg_connection* c, int bits, char* data, std::size_t len, void* self) {
  const int opcode = bits & 0xf;
  if (opcode == MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE) return 0;
  if (opcode == MG_WEBSOCKET_OPCODE_TEXT)
    static_cast<ConsoleServer*>(self)->handle_message(c, std::string(data, len));
  return 1;
}

void ConsoleServer::handle_message(mg_connection* c, const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("type") || !j["type"].is_string()) {
    send_to(c, nlohmann::json{{"type", "error"}, {"why", "not a console message (a JSON object with a type)"}}
                   .dump());
    return;
  }
  const std::string type = j["type"];
  if (type == "token") {
    const bool ok =
        !opt_.token.empty() && j.contains("token") && j["token"].is_string() && j["token"] == opt_.token;
    {
      std::lock_guard<std::mutex> l(mu_);
      if (ok) clients_[c].may_drive = true;
    }
    send_to(c, nlohmann::json{{"type", "token"}, {"ok", ok}}.dump());
    return;
  }
  if (type != "drive") {
    send_to(c, nlohmann::json{{"type", "error"}, {"why", "unknown message type '" + type + "'"}}.dump());
    return;
  }
  const auto& v = j.contains("v") ? j["v"] : nlohmann::json();
  if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number() ||
      !std::isfinite(v[0].get<double>()) || !std::isfinite(v[1].get<double>())) {
    send_to(c,
            nlohmann::json{{"type", "error"}, {"why", "drive: v must be [v_long, v_lat], two finite numbers"}}
                .dump());
    return;
  }
  double vl = v[0], vt = v[1];
  const double n = std::hypot(vl, vt);
  if (n > kMaxDriveSpeed) vl *= kMaxDriveSpeed / n, vt *= kMaxDriveSpeed / n;
  bool refused = false;
  {
    std::lock_guard<std::mutex> l(mu_);
    const auto it = clients_.find(c);
    if (it == clients_.end() || !it->second.may_drive) {
      refused = true;
    } else {
      drive_long_ = vl;
      drive_lat_ = vt;
      drive_ns_ = now_ns();
    }
  }
  if (refused)
    send_to(
        c,
        nlohmann::json{
            {"type", "error"},
            {"why",
             "view only: this console drives from the loopback address or with the token (--console-token)"}}
            .dump());
}

void ConsoleServer::send_to(mg_connection* c, const std::string& text) {
  std::lock_guard<std::mutex> l(send_mu_);
  {
    std::lock_guard<std::mutex> m(mu_);
    if (!clients_.count(c)) return;
  }
  mg_websocket_write(c, MG_WEBSOCKET_OPCODE_TEXT, text.data(), text.size());
}

void ConsoleServer::sender() {
  std::vector<std::string> batch(kMaxQueued);
  for (std::string& r : batch) r.reserve(kRowCapacity);
  std::vector<mg_connection*> to, fresh;
  std::string hello, header, end;
  bool has_header = false;
  for (;;) {
    std::size_t n = 0;
    {
      std::unique_lock<std::mutex> l(mu_);
      cv_.wait(l, [&] { return stop_ || count_ > 0 || !fresh_.empty() || !end_.empty(); });
      if (stop_) return;
    }
    // send_mu_ before the snapshot of the pages: none of them can close until they are written to
    // (on_ws_close waits for send_mu_)
    std::lock_guard<std::mutex> sending(send_mu_);
    {
      std::lock_guard<std::mutex> l(mu_);
      for (; count_ > 0; --count_, head_ = (head_ + 1) % ring_.size()) batch[n++].swap(ring_[head_]);
      fresh.assign(fresh_.begin(), fresh_.end());
      fresh_.clear();
      to.clear();
      for (const auto& [c, info] : clients_) to.push_back(c);
      header = nlohmann::json{{"type", "header"}, {"columns", header_}}.dump();
      has_header = !header_.empty();
      end.swap(end_);
      end_.clear();
    }
    for (mg_connection* c : fresh) {
      bool may_drive = false;
      {
        std::lock_guard<std::mutex> m(mu_);
        const auto it = clients_.find(c);
        if (it == clients_.end()) continue;
        may_drive = it->second.may_drive;
      }
      hello = nlohmann::json{{"type", "hello"},
                             {"live", opt_.live},
                             {"may_drive", may_drive},
                             {"takes_token", opt_.drivable && !opt_.token.empty()}}
                  .dump();
      mg_websocket_write(c, MG_WEBSOCKET_OPCODE_TEXT, hello.data(), hello.size());
      if (has_header) mg_websocket_write(c, MG_WEBSOCKET_OPCODE_TEXT, header.data(), header.size());
    }
    for (std::size_t k = 0; k <= n; ++k) {
      const std::string& line = k < n ? batch[k] : end;
      if (line.empty()) continue;
      for (mg_connection* c : to) mg_websocket_write(c, MG_WEBSOCKET_OPCODE_TEXT, line.data(), line.size());
    }
  }
}

}  // namespace imavm::console
