#pragma once
/// @file console_server.hpp
/// The operator console's server: an HTTP page and a WebSocket on civetweb (Debian's
/// libcivetweb-dev), run on civetweb's own threads so that the control loop that feeds it only
/// copies a line into a queue.
///
/// What it serves:
///   GET /                  the console (the front end built from apps/console/web/, offline: no CDN)
///   GET /api/info          {"live": bool, "files": [NAME...]}
///   GET /api/scene         the scene: obstacles, map boxes, robots' footprint and wheels, goal
///                          (scene_json.hpp)
///   GET /run/NAME          a run file added with add_file() (imavm_view: signals.csv, summary.json)
///   WS  /ws                live: {"type":"hello",...}, {"type":"header","columns":...}, then one
///                          signals.csv line per control tick (the same columns as the run's log)
///                          and, from imavm_sim, a line "S t n x y ... m ax ay bx by ..." of the
///                          leader's P_aug and virtual links (world, cm);
///                          the page sends {"type":"drive","v":[v_long, v_lat]} while a key or a
///                          gamepad axis is held
///
/// Who may drive: a connection from the loopback address, or one that sent the token given with
/// --console-token. Others are served view-only (their drive messages are refused, with a reason
/// sent back). The console binds the loopback address unless --console-bind says otherwise.
///
/// Why civetweb: one C library from Debian that serves files and WebSockets with its own worker
/// threads and a callback API of a dozen calls. Boost.Beast would need an Asio event loop written
/// here, libwebsockets a protocol table and its own service loop in one of our threads.

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

struct mg_context;
struct mg_connection;

namespace imavm::console {

struct ConsoleOptions {
  std::string bind = "127.0.0.1";  ///< address to listen on (--console-bind)
  int port = 8080;                 ///< 0: any free port (port() tells which)
  std::string web_root;            ///< the built front end (index.html, app.js, app.css)
  std::string token;               ///< "": only loopback connections drive
  bool live = true;                ///< false: a replay (imavm_view): no stream, no driving
  bool drivable = false;           ///< the pages may drive (imavm_sim --device web); else all are view-only
};

/// The operator's input from the page: body-frame intent [v_long, v_lat] [m/s] and when it came.
struct DriveInput {
  double v_long = 0, v_lat = 0;
  double age_s = 1e9;  ///< since the last drive message [s] (1e9: none yet)
  bool any = false;    ///< a page has driven at least once
};

class ConsoleError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class ConsoleServer {
 public:
  /// Starts serving. Throws ConsoleError naming the option (a missing web root, a port in use).
  explicit ConsoleServer(const ConsoleOptions& opt);
  ~ConsoleServer();
  ConsoleServer(const ConsoleServer&) = delete;
  ConsoleServer& operator=(const ConsoleServer&) = delete;

  /// The scene (/api/scene) and the log's header line (sent to each page as it connects).
  void set_scene(std::string json);
  void set_header(std::string csv_header);
  /// Serves `path` at /run/NAME.
  void add_file(const std::string& name, const std::string& path);
  /// Queues one signals.csv line (without its newline) for every connected page. Real-time safe:
  /// it never waits (a line that finds the queue's lock taken is dropped and counted) and allocates
  /// nothing (the queue's lines are reserved at construction); the sender thread writes. A page
  /// too slow to keep up loses the oldest lines.
  void publish(const std::string& csv_row);
  /// Queues the leader's P_aug (`n` x, y pairs) and virtual links (`m` ax, ay, bx, by quadruples)
  /// of the control tick at t, as the line "S t n x y ... m ax ay bx by ..." (world, cm). Formats
  /// into a reserved line (no allocation up to 1000 points and 300 links) and publishes it.
  void publish_scan(double t, const double* points, std::size_t n, const double* links, std::size_t m);
  /// Lines dropped so far (lock taken or queue full).
  std::uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  /// Tells the pages the run has ended (the page shows it; not a lost link).
  void publish_end(const std::string& why);
  /// The last drive input a permitted page sent.
  DriveInput drive() const;
  /// The operator's intent [v_long, v_lat] [m/s] a device renders: the last drive input, or zero
  /// when none came within kDeadMan (a closed or silent page stops the formation).
  std::array<double, 2> held_intent() const {
    const DriveInput d = drive();
    return d.any && d.age_s < kDeadMan ? std::array<double, 2>{d.v_long, d.v_lat}
                                       : std::array<double, 2>{0, 0};
  }
  /// A RunLog tap (RunOptions::row_tap): the header to set_header(), each row to publish().
  void tap(const std::string& line, bool header) {
    if (header)
      set_header(line);
    else
      publish(line);
  }
  /// How long a drive input holds [s]: 10 control periods at 20 Hz.
  static constexpr double kDeadMan = 0.5;

  int port() const { return port_; }
  std::string url() const;

  /// The drive message's body-frame intent is clamped to this norm [m/s].
  static constexpr double kMaxDriveSpeed = 2.0;

 private:
  static int on_scene(mg_connection* c, void* self);
  static int on_info(mg_connection* c, void* self);
  static int on_run_file(mg_connection* c, void* self);
  static int on_ws_connect(const mg_connection* c, void* self);
  static void on_ws_ready(mg_connection* c, void* self);
  static int on_ws_data(mg_connection* c, int bits, char* data, std::size_t len, void* self);
  static void on_ws_close(const mg_connection* c, void* self);
  void sender();
  void handle_message(mg_connection* c, const std::string& text);
  void send_to(mg_connection* c, const std::string& text);

  ConsoleOptions opt_;
  mg_context* ctx_ = nullptr;
  int port_ = 0;
  std::string scene_ = "{}", header_;
  std::map<std::string, std::string> files_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::string> ring_;  ///< the queue: count_ lines from head_
  std::size_t head_ = 0, count_ = 0;
  std::string end_;
  std::string scan_line_;  ///< publish_scan's line (the control thread's)
  std::atomic<std::uint64_t> dropped_{0};
  struct Client {
    bool may_drive = false;
  };
  std::map<mg_connection*, Client> clients_;
  std::set<mg_connection*> fresh_;  ///< connected, hello and header not yet sent
  std::mutex send_mu_;              ///< one writer per connection at a time
  bool stop_ = false;
  std::thread sender_;
  double drive_long_ = 0, drive_lat_ = 0;
  std::int64_t drive_ns_ = 0;  ///< steady clock of the last drive message (0: none)
};

}  // namespace imavm::console
