#pragma once
/// @file renderer.hpp
/// Headless OpenGL rendering of a run with OSMesa (software, no display, no GPU): the world's
/// obstacles, the robots' footprints and their trails, top-down or in 3-D perspective, to RGBA
/// pixels and PNG files.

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

  /// Draws the scenario's world and the frame; returns the RGBA image, row 0 at the top.
  const std::vector<std::uint8_t>& render(const Scenario& sc, const Frame& f, View view);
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
};

}  // namespace imavm::sim
