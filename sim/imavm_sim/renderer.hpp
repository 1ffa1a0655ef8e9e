#pragma once
/// @file renderer.hpp
/// Headless OpenGL rendering of a run with OSMesa (software, no display, no GPU), top-down or in
/// 3-D perspective, to RGBA pixels, PNG files and (through ffmpeg) MP4: the obstacles with their
/// height (lit and shaded in perspective), the map, the moving obstacles, each robot from the
/// URDF (its collision box raised on four wheels at l_x, l_y of Eq. (4), radius r, and a heading
/// mark), the trails, the goal, the leader's LiDAR beams and the force on the operator's hand.
/// The camera is framed on the scene's extent.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "imavm_sim/scenario.hpp"

namespace imavm::sim {

/// Robot states of one instant, and the trail each robot left up to it.
struct Frame {
  double t = 0;
  std::vector<Vec3<double>> poses;      ///< [x, y, theta] per robot (leader first)
  std::vector<std::vector<V2>> trails;  ///< per robot, oldest first
  std::vector<V2> movers;               ///< where each moving obstacle is (Scenario::movers' order)
  V2 force_B = V2::Zero();  ///< F_master, the force on the operator's hand (leader body frame) [N]
};

/// The frames of a run directory (signals.csv written by imavm_sim).
std::vector<Frame> load_frames(const std::string& run_dir, std::size_t trail_stride = 4);

enum class View { top, perspective };

/// Colour of robot i (RGBA 0-255), leader first; also used by tests to find the robots.
std::array<std::uint8_t, 3> robot_color(std::size_t i);

class Renderer {
 public:
  /// Throws imavm::Error when OSMesa cannot create a context.
  Renderer(int width, int height);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Fixes the camera on the extent of the world and of every frame (the robots' whole paths), so
  /// that a frame sequence keeps one framing. Without it, each render frames its own frame.
  void frame_on(const Scenario& sc, const std::vector<Frame>& frames);
  /// Draws the scenario's world and the frame; returns the RGBA image, row 0 at the top.
  const std::vector<std::uint8_t>& render(const Scenario& sc, const Frame& f, View view);
  /// The columns [first, last] of the last image that differ from the background: how much of
  /// the frame's width the scene fills.
  std::array<int, 2> drawn_columns() const;
  /// Pixel (column, row) of a world point in the last top-down render (for tests and overlays).
  std::array<int, 2> to_pixel(const V2& p_W) const;
  /// Writes the last image as PNG; throws imavm::Error on failure.
  void write_png(const std::string& path) const;

  int width() const { return w_; }
  int height() const { return h_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int w_, h_;
  std::vector<std::uint8_t> rgba_;
  double cx_ = 0, cy_ = 0, half_ = 1;  // top view window: centre and half height [m]
  std::array<double, 4> fixed_{};      // frame_on's extent [x0, y0, x1, y1] (unset: x0 > x1)
  bool fixed_set_ = false;
};

/// The world box [x0, y0, x1, y1] a run's images are framed on: the obstacles, the goal, the start
/// and every frame's robots, trails and moving obstacles.
std::array<double, 4> scene_extent(const Scenario& sc, const std::vector<Frame>& frames);
/// An image size of `width` whose aspect follows the extent's (height from a third of the width to
/// 1.25 times it, even), so that the scene fills the frame: what imavm_render uses without --size.
std::array<int, 2> fitted_size(const std::array<double, 4>& extent, int width);

/// The leader's LiDAR beams at a pose, as the scene's geometry returns them (no noise): the end of
/// each of `beams` beams over 360 deg, at `range` or where it meets an obstacle (the moving ones
/// at `movers`). For drawing; the simulator's LiDAR is ODE's ray casts (physics_world.hpp).
std::vector<V2> scan_ends(const Scenario& sc, const Vec3<double>& pose, const std::vector<V2>& movers,
                          int beams, double range);

}  // namespace imavm::sim
