#pragma once
/// @file run_log.hpp
/// A run's files: signals.csv (one row per control tick, its columns declared once as tables in
/// run_log.cpp), contacts.csv (one row per contact onset), summary.json and the resolved
/// scenario.yaml. They are written to DIR/.NAME.tmp,
/// which holds a PARTIAL note until commit() renames it to DIR/NAME: a run that fails or is killed
/// leaves nothing that looks finished.

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "imavm/control/leader_controller.hpp"
#include "imavm_sim/link.hpp"
#include "imavm_sim/runner.hpp"

namespace imavm::sim {

class RunLog {
 public:
  /// What one control tick's row is read from.
  struct Row {
    double t;                          ///< [s]
    const std::vector<V3>& poses;      ///< every robot's true [x, y, theta] (W), leader first
    const std::vector<V3>& vels;       ///< every robot's true [vx, vy, omega] (W)
    const V2& v_cmd;                   ///< the delayed command the leader used [m/s]
    const MasterTelemetry& m;          ///< what the master measured
    const LeaderOutput<double>& lo;    ///< the leader controller's output
    const std::vector<double>& f_err;  ///< each robot's distance to its slot [m] (leader: 0)
    const std::vector<V3>& tau;        ///< each follower's generalized force (W) ([0] unused)
    const std::vector<V2>&
        v_ref;             ///< each follower's filtered velocity reference ([0]: the leader's, unused)
    double min_clearance;  ///< smallest clearance of any robot to anything [m]
    const std::vector<V2>* movers;  ///< each moving obstacle's position (W), or nullptr: none
  };

  /// Creates DIR/.NAME.tmp with signals.csv's header for `robots` robots and `movers` moving
  /// obstacles (their positions, mover0_x, ..., last). Throws InputError when the directory or the
  /// file cannot be made.
  /// Each line written (without its newline) also goes to `tap` when given: the header first
  /// (`header` true), then every row (the console streams them).
  using RowTap = std::function<void(const std::string& line, bool header)>;
  RunLog(const std::string& out_dir, const std::string& name, std::size_t robots, std::size_t movers = 0,
         RowTap tap = {});
  /// Not committed: removes the temporary directory.
  ~RunLog();
  RunLog(const RunLog&) = delete;
  RunLog& operator=(const RunLog&) = delete;

  /// Appends one row; whole lines reach the file at least once per simulated second. Allocates
  /// nothing after the first row.
  void write(const Row& r);
  /// Writes contacts.csv, summary.json and scenario.yaml, and renames the directory into place;
  /// returns its path.
  std::string commit(const RunSummary& sum, const YAML::Node& resolved,
                     const std::vector<ContactEvent>& contacts = {});

 private:
  void put(double v);

  RowTap tap_;
  std::filesystem::path final_dir_, tmp_dir_;
  std::ofstream csv_;
  std::string row_;
  std::size_t n_, movers_;
  double next_flush_ = 1.0;
  bool open_ = false;
};

}  // namespace imavm::sim
