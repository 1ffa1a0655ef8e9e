#include "imavm_sim/renderer.hpp"
#include "imavm_sim/robot_model.hpp"

#include <GL/gl.h>
#include <GL/osmesa.h>
#include <png.h>
#include <Eigen/Dense>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace imavm::sim {

struct Renderer::Impl {
  OSMesaContext ctx = nullptr;
  std::vector<std::uint8_t> buffer;  // bottom-up, as OSMesa writes it
  std::string robot;                 // the URDF the robot was read from
  RobotModel model;                  // its collision box and wheels
};

std::array<std::uint8_t, 3> robot_color(std::size_t i) {
  static const std::array<std::uint8_t, 3> c[] = {{31, 119, 180},  {255, 127, 14}, {44, 160, 44},
                                                  {148, 103, 189}, {140, 86, 75},  {227, 119, 194}};
  if (i < 6) return c[i];
  // beyond the palette: hues a golden angle apart (never repeating), saturation and value fixed;
  // scripts/plot_run.py draws the same colours
  const double h = std::fmod(0.1 + 0.6180339887498949 * double(i - 6), 1.0) * 6.0, s = 0.65, v = 0.85;
  const int k = int(h);
  const double f = h - k, p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  const double rgb[6][3] = {{v, t, p}, {q, v, p}, {p, v, t}, {p, q, v}, {t, p, v}, {v, p, q}};
  auto byte = [](double x) { return std::uint8_t(std::lround(255.0 * x)); };
  return {byte(rgb[k % 6][0]), byte(rgb[k % 6][1]), byte(rgb[k % 6][2])};
}

std::vector<Frame> load_frames(const std::string& run_dir, std::size_t trail_stride) {
  std::ifstream in(run_dir + "/signals.csv");
  if (!in) throw Error("cannot read " + run_dir + "/signals.csv");
  std::string line;
  std::getline(in, line);
  std::vector<std::string> head;
  {
    std::stringstream hs(line);
    for (std::string h; std::getline(hs, h, ',');) head.push_back(h);
  }
  std::vector<std::size_t> cols;  // x column of each robot (y, theta follow): leader_x, f1_x, f2_x, ...
  for (std::size_t c = 0; c < head.size(); ++c) {
    const std::string& h = head[c];
    bool robot = h == "leader_x";
    if (!robot && h.size() > 3 && h[0] == 'f' && h.compare(h.size() - 2, 2, "_x") == 0) {
      robot = true;
      for (std::size_t k = 1; k + 2 < h.size(); ++k)
        robot &= std::isdigit(static_cast<unsigned char>(h[k])) != 0;
    }
    if (robot) cols.push_back(c);
  }
  std::vector<std::size_t> mover_cols;  // mover0_x, mover1_x, ... (y follows)
  for (std::size_t k = 0;; ++k) {
    const auto it = std::find(head.begin(), head.end(), "mover" + std::to_string(k) + "_x");
    if (it == head.end()) break;
    mover_cols.push_back(std::size_t(it - head.begin()));
  }
  const auto col = [&](const char* name) {
    const auto it = std::find(head.begin(), head.end(), name);
    return it == head.end() ? std::size_t(-1) : std::size_t(it - head.begin());
  };
  const std::size_t fx = col("F_master_x"), fy = col("F_master_y");
  std::vector<Frame> frames;
  std::vector<std::vector<V2>> trails(cols.size());
  std::size_t row = 0;
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) v.push_back(std::stod(cell));
    Frame f;
    f.t = v[0];
    for (std::size_t r = 0; r < cols.size(); ++r) {
      f.poses.emplace_back(v[cols[r]], v[cols[r] + 1], v[cols[r] + 2]);
      if (row % trail_stride == 0) trails[r].emplace_back(v[cols[r]], v[cols[r] + 1]);
    }
    f.trails = trails;
    for (std::size_t c : mover_cols) f.movers.emplace_back(v[c], v[c + 1]);
    if (fx < v.size() && fy < v.size()) f.force_B = V2(v[fx], v[fy]);
    frames.push_back(std::move(f));
    ++row;
  }
  return frames;
}

Renderer::Renderer(int width, int height) : impl_(std::make_unique<Impl>()), w_(width), h_(height) {
  impl_->ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
  if (!impl_->ctx) throw Error("OSMesa: cannot create an offscreen OpenGL context");
  impl_->buffer.assign(std::size_t(w_) * std::size_t(h_) * 4, 0);
  if (!OSMesaMakeCurrent(impl_->ctx, impl_->buffer.data(), GL_UNSIGNED_BYTE, w_, h_))
    throw Error("OSMesa: cannot bind the offscreen buffer");
}

Renderer::~Renderer() {
  if (impl_->ctx) OSMesaDestroyContext(impl_->ctx);
}

namespace {

constexpr double kObstacleHeight = 0.5;  ///< static obstacles and the map's walls [m]
constexpr double kMoverHeight = 1.2;     ///< moving obstacles (people, carts) [m]
constexpr std::array<std::uint8_t, 3> kBackground = {247, 247, 242};

/// A prism over a rotated rectangle, from z0 to z1, with outward normals (lit in perspective).
void box_prism(double cx, double cy, double lx, double ly, double yaw, double z0, double z1, bool top_only) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  double px[4], py[4];
  const double u[4][2] = {{-lx / 2, -ly / 2}, {lx / 2, -ly / 2}, {lx / 2, ly / 2}, {-lx / 2, ly / 2}};
  for (int k = 0; k < 4; ++k) {
    px[k] = cx + c * u[k][0] - s * u[k][1];
    py[k] = cy + s * u[k][0] + c * u[k][1];
  }
  glBegin(GL_QUADS);
  glNormal3d(0, 0, 1);
  for (int k = 0; k < 4; ++k) glVertex3d(px[k], py[k], z1);
  glEnd();
  if (top_only) return;
  glBegin(GL_QUADS);
  for (int k = 0; k < 4; ++k) {
    const int j = (k + 1) % 4;
    const double nx = py[j] - py[k], ny = -(px[j] - px[k]), nn = std::hypot(nx, ny);
    glNormal3d(nx / nn, ny / nn, 0);
    glVertex3d(px[k], py[k], z0);
    glVertex3d(px[j], py[j], z0);
    glVertex3d(px[j], py[j], z1);
    glVertex3d(px[k], py[k], z1);
  }
  glEnd();
}

/// A vertical cylinder from z0 to z1.
void cylinder(double cx, double cy, double r, double z0, double z1, bool top_only) {
  constexpr int n = 40;
  glBegin(GL_TRIANGLE_FAN);
  glNormal3d(0, 0, 1);
  glVertex3d(cx, cy, z1);
  for (int k = 0; k <= n; ++k)
    glVertex3d(cx + r * std::cos(k * 2 * M_PI / n), cy + r * std::sin(k * 2 * M_PI / n), z1);
  glEnd();
  if (top_only) return;
  glBegin(GL_QUAD_STRIP);
  for (int k = 0; k <= n; ++k) {
    const double a = k * 2 * M_PI / n;
    glNormal3d(std::cos(a), std::sin(a), 0);
    glVertex3d(cx + r * std::cos(a), cy + r * std::sin(a), z0);
    glVertex3d(cx + r * std::cos(a), cy + r * std::sin(a), z1);
  }
  glEnd();
}

/// A wheel: a cylinder about the body's y axis at (wx, wy) of a robot at pose q.
void wheel(const Vec3<double>& q, double wx, double wy, double r, double width) {
  constexpr int n = 16;
  const double c = std::cos(q(2)), s = std::sin(q(2));
  const double x = q(0) + c * wx - s * wy, y = q(1) + s * wx + c * wy;
  const double ax = -s, ay = c;  // the axle, along the body's y
  glBegin(GL_QUAD_STRIP);
  for (int k = 0; k <= n; ++k) {
    const double a = k * 2 * M_PI / n;
    // rim point: along the body's x (c, s) and z
    const double ex = std::cos(a) * c, ey = std::cos(a) * s, ez = std::sin(a);
    glNormal3d(ex, ey, ez);
    glVertex3d(x + r * ex - 0.5 * width * ax, y + r * ey - 0.5 * width * ay, r + r * ez);
    glVertex3d(x + r * ex + 0.5 * width * ax, y + r * ey + 0.5 * width * ay, r + r * ez);
  }
  glEnd();
}

void set_color(const std::array<std::uint8_t, 3>& c) { glColor3ub(c[0], c[1], c[2]); }

/// An arrow from a to b at height z, its head `head` long.
void arrow(const V2& a, const V2& b, double z, double head) {
  const V2 d = b - a;
  const double n = d.norm();
  if (n < 1e-6) return;
  const V2 u = d / n, w(-u.y(), u.x());
  const double h = std::min(head, 0.5 * n);
  const V2 base = b - h * u;
  glBegin(GL_LINES);
  glVertex3d(a.x(), a.y(), z);
  glVertex3d(base.x(), base.y(), z);
  glEnd();
  glBegin(GL_TRIANGLES);
  glNormal3d(0, 0, 1);
  glVertex3d(b.x(), b.y(), z);
  glVertex3d(base.x() + 0.45 * h * w.x(), base.y() + 0.45 * h * w.y(), z);
  glVertex3d(base.x() - 0.45 * h * w.x(), base.y() - 0.45 * h * w.y(), z);
  glEnd();
}

/// The world box [x0, y0, x1, y1] of the obstacles, the goal, the trails, poses and movers of `frames`.
std::array<double, 4> extent(const Scenario& sc, const Frame* const* frames, std::size_t n) {
  std::array<double, 4> e{1e18, 1e18, -1e18, -1e18};
  auto grow = [&](double x, double y, double m) {
    e[0] = std::min(e[0], x - m), e[1] = std::min(e[1], y - m), e[2] = std::max(e[2], x + m),
    e[3] = std::max(e[3], y + m);
  };
  for (const auto& o : sc.obstacles) {
    if (o.type == Obstacle::Type::wall) {
      for (const auto& p : o.points) grow(p.x(), p.y(), 0.5 * o.thickness);
    } else {
      grow(o.center.x(), o.center.y(), o.type == Obstacle::Type::cylinder ? o.radius : 0.5 * o.size.norm());
    }
  }
  for (std::size_t k = 0; k < n; ++k) {
    for (const auto& tr : frames[k]->trails)
      for (const auto& p : tr) grow(p.x(), p.y(), 0.4);
    for (const auto& q : frames[k]->poses) grow(q(0), q(1), 0.4);
    for (const auto& m : frames[k]->movers) grow(m.x(), m.y(), 0.3);
  }
  if (sc.has_goal) grow(sc.goal.x(), sc.goal.y(), sc.goal_radius);
  grow(sc.leader_pose.p_W.x(), sc.leader_pose.p_W.y(), 0.5);
  return e;
}

using M4 = Eigen::Matrix4d;
using V3d = Eigen::Vector3d;

/// gluLookAt's matrix.
M4 look_at(const V3d& eye, const V3d& target, const V3d& up) {
  const V3d f = (target - eye).normalized(), s = f.cross(up).normalized(), u = s.cross(f);
  M4 m = M4::Identity();
  m.block<1, 3>(0, 0) = s.transpose();
  m.block<1, 3>(1, 0) = u.transpose();
  m.block<1, 3>(2, 0) = -f.transpose();
  m(0, 3) = -s.dot(eye);
  m(1, 3) = -u.dot(eye);
  m(2, 3) = f.dot(eye);
  return m;
}

}  // namespace

std::vector<V2> scan_ends(const Scenario& sc, const Vec3<double>& pose, const std::vector<V2>& movers,
                          int beams, double range) {
  std::vector<V2> ends;
  const V2 o(pose(0), pose(1));
  auto dist = [&](const V2& p) {
    double d = 1e18;
    for (const auto& ob : sc.obstacles) d = std::min(d, obstacle_distance(ob, p));
    for (std::size_t k = 0; k < sc.movers.size() && k < movers.size(); ++k) {
      Obstacle m = sc.movers[k].shape;
      m.center = movers[k];
      d = std::min(d, obstacle_distance(m, p));
    }
    return d;
  };
  for (int b = 0; b < beams; ++b) {
    const double a = pose(2) + 2 * M_PI * b / beams;
    const V2 u(std::cos(a), std::sin(a));
    double t = 0.0;
    // sphere tracing: the step is the distance to the nearest surface, so no surface is crossed
    for (int it = 0; it < 200 && t < range; ++it) {
      const double d = dist(o + t * u);
      if (d < 2e-3) break;
      t += d;
    }
    ends.push_back(o + std::min(t, range) * u);
  }
  return ends;
}

std::array<double, 4> scene_extent(const Scenario& sc, const std::vector<Frame>& frames) {
  std::vector<const Frame*> p;
  for (const auto& f : frames) p.push_back(&f);
  return extent(sc, p.data(), p.size());
}

std::array<int, 2> fitted_size(const std::array<double, 4>& e, int width) {
  const double ratio = (e[3] - e[1]) / std::max(e[2] - e[0], 1e-6);
  const double h = std::clamp(double(width) * ratio * 1.06, double(width) / 3.0, 1.25 * double(width));
  return {width + width % 2, 2 * int(std::lround(h / 2.0))};
}

void Renderer::frame_on(const Scenario& sc, const std::vector<Frame>& frames) {
  fixed_ = scene_extent(sc, frames);
  fixed_set_ = true;
}

std::array<int, 2> Renderer::drawn_columns() const {
  int first = w_, last = -1;
  for (int r = 0; r < h_; ++r)
    for (int c = 0; c < w_; ++c) {
      const std::uint8_t* px = rgba_.data() + (std::size_t(r) * std::size_t(w_) + std::size_t(c)) * 4;
      if (std::abs(int(px[0]) - kBackground[0]) + std::abs(int(px[1]) - kBackground[1]) +
              std::abs(int(px[2]) - kBackground[2]) >
          12) {
        first = std::min(first, c);
        last = std::max(last, c);
      }
    }
  return {first, last};
}

const std::vector<std::uint8_t>& Renderer::render(const Scenario& sc, const Frame& f, View view) {
  // the robots drawn from the URDF, as the physics and the safety filter use it
  if (impl_->robot != sc.robot) {
    impl_->model = load_robot_model(sc.robot);
    impl_->robot = sc.robot;
  }
  const RobotModel& rm = impl_->model;
  const Frame* one = &f;
  const std::array<double, 4> e = fixed_set_ ? fixed_ : extent(sc, &one, 1);
  const double x0 = e[0], y0 = e[1], x1 = e[2], y1 = e[3];
  const double aspect = double(w_) / double(h_);
  cx_ = 0.5 * (x0 + x1);
  cy_ = 0.5 * (y0 + y1);
  // a margin of 3 % of the larger side: the scene fills the frame
  half_ = std::max(0.5 * (y1 - y0), 0.5 * (x1 - x0) / aspect) * 1.03 + 0.05;

  glViewport(0, 0, w_, h_);
  glClearColor(kBackground[0] / 255.0f, kBackground[1] / 255.0f, kBackground[2] / 255.0f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDisable(GL_LIGHTING);
  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  glMatrixMode(GL_MODELVIEW);
  glLoadIdentity();
  const bool top = view == View::top;
  if (top) {
    glMatrixMode(GL_PROJECTION);
    glOrtho(cx_ - half_ * aspect, cx_ + half_ * aspect, cy_ - half_, cy_ + half_, -10.0, 10.0);
    glMatrixMode(GL_MODELVIEW);
  } else {
    // a camera above and behind the scene's lower-left, its window fitted to the projected box of
    // the scene (an off-axis frustum), at the azimuth that makes the scene widest in the frame
    const V3d c(cx_, cy_, 0.0);
    const double diag = std::hypot(x1 - x0, y1 - y0), dist = 1.3 * diag + 2.0, el = 38.0 * M_PI / 180.0;
    const double near = 0.1;
    M4 best_view = M4::Identity();
    double best_fill = -1, bl = 0, br = 0, bb = 0, bt = 0;
    // azimuths in order of preference (from behind and to the right of the x axis' start); the
    // first that fills 90 % of the width wins, else the one that fills most
    for (double az_deg : {240.0, 230.0, 250.0, 220.0, 260.0, 210.0, 200.0}) {
      if (best_fill >= 0.9) break;
      const double az = az_deg * M_PI / 180.0;
      const V3d eye = c + dist * V3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      const M4 v = look_at(eye, c, V3d::UnitZ());
      double xmin = 1e18, xmax = -1e18, ymin = 1e18, ymax = -1e18;
      for (double X : {x0, x1})
        for (double Y : {y0, y1})
          for (double Z : {0.0, kObstacleHeight}) {
            const Eigen::Vector4d q = v * Eigen::Vector4d(X, Y, Z, 1.0);
            const double xn = near * q.x() / -q.z(), yn = near * q.y() / -q.z();
            xmin = std::min(xmin, xn), xmax = std::max(xmax, xn), ymin = std::min(ymin, yn),
            ymax = std::max(ymax, yn);
          }
      double W = (xmax - xmin) * 1.04, H = (ymax - ymin) * 1.04;
      if (W / H < aspect)
        W = H * aspect;
      else
        H = W / aspect;
      const double fill = (xmax - xmin) / W;
      if (fill > best_fill + 1e-9) {
        best_fill = fill;
        best_view = v;
        const double mx = 0.5 * (xmin + xmax), my = 0.5 * (ymin + ymax);
        bl = mx - W / 2, br = mx + W / 2, bb = my - H / 2, bt = my + H / 2;
      }
    }
    glMatrixMode(GL_PROJECTION);
    glFrustum(bl, br, bb, bt, near, 10.0 * dist);
    glMatrixMode(GL_MODELVIEW);
    glLoadMatrixd(best_view.data());
    // one light from above the camera's left shoulder, colour from glColor
    glEnable(GL_LIGHTING);
    glEnable(GL_LIGHT0);
    glEnable(GL_COLOR_MATERIAL);
    glColorMaterial(GL_FRONT_AND_BACK, GL_AMBIENT_AND_DIFFUSE);
    glEnable(GL_NORMALIZE);
    const GLfloat pos[4] = {-0.4f, -0.6f, 1.0f, 0.0f}, amb[4] = {0.45f, 0.45f, 0.45f, 1.0f},
                  dif[4] = {0.65f, 0.65f, 0.65f, 1.0f}, none[4] = {0, 0, 0, 1};
    glLightfv(GL_LIGHT0, GL_POSITION, pos);
    glLightfv(GL_LIGHT0, GL_AMBIENT, none);
    glLightfv(GL_LIGHT0, GL_DIFFUSE, dif);
    glLightModelfv(GL_LIGHT_MODEL_AMBIENT, amb);
  }
  auto lighting = [&](bool on) {
    if (top) return;
    if (on)
      glEnable(GL_LIGHTING);
    else
      glDisable(GL_LIGHTING);
  };
  // ground grid, 1 m
  lighting(false);
  glColor3ub(222, 222, 216);
  glLineWidth(1.0f);
  glBegin(GL_LINES);
  for (double g = std::floor(x0); g <= x1 + 1e-9; g += 1.0) {
    glVertex3d(g, y0, -0.001);
    glVertex3d(g, y1, -0.001);
  }
  for (double g = std::floor(y0); g <= y1 + 1e-9; g += 1.0) {
    glVertex3d(x0, g, -0.001);
    glVertex3d(x1, g, -0.001);
  }
  glEnd();
  // the goal
  if (sc.has_goal) {
    glColor3ub(190, 230, 195);
    glBegin(GL_TRIANGLE_FAN);
    glVertex3d(sc.goal.x(), sc.goal.y(), 0.0);
    for (int k = 0; k <= 48; ++k)
      glVertex3d(sc.goal.x() + sc.goal_radius * std::cos(k * 2 * M_PI / 48),
                 sc.goal.y() + sc.goal_radius * std::sin(k * 2 * M_PI / 48), 0.0);
    glEnd();
  }
  // trails, on the floor
  glLineWidth(2.5f);
  for (std::size_t i = 0; i < f.poses.size() && i < f.trails.size(); ++i) {
    set_color(robot_color(i));
    glBegin(GL_LINE_STRIP);
    for (const auto& p : f.trails[i]) glVertex3d(p.x(), p.y(), 0.005);
    glVertex3d(f.poses[i](0), f.poses[i](1), 0.005);
    glEnd();
  }
  // the leader's LiDAR beams (every 4th of the centre LiDAR's), faint red
  if (!f.poses.empty()) {
    const int beams = std::max(8, sc.lidar_beams / 4);
    const auto ends = scan_ends(sc, f.poses[0], f.movers, beams, sc.lidar_range);
    // from the chassis' edge, at half its height (the chassis hides them where they start)
    const double zb = top ? 0.008 : rm.params.wheel_radius + 0.5 * rm.height, start = 0.5 * rm.length;
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    glColor4ub(220, 60, 50, 90);
    glLineWidth(1.0f);
    glBegin(GL_LINES);
    for (const V2& p : ends) {
      const V2 o = f.poses[0].head<2>(), d = p - o;
      if (d.norm() <= start) continue;
      const V2 a = o + start * d.normalized();
      glVertex3d(a.x(), a.y(), zb);
      glVertex3d(p.x(), p.y(), zb);
    }
    glEnd();
    glDisable(GL_BLEND);
    glColor3ub(205, 45, 35);
    glPointSize(3.0f);
    glBegin(GL_POINTS);
    for (const V2& p : ends)
      if ((p - f.poses[0].head<2>()).norm() < sc.lidar_range - 1e-3) glVertex3d(p.x(), p.y(), zb);
    glEnd();
  }
  // obstacles: static grey (the map's darker), moving amber, with height; outlined from above
  lighting(true);
  const std::size_t first_map = sc.obstacles.size() - sc.map_boxes;
  auto draw_obstacle = [&](const Obstacle& o, const V2& at, double h) {
    if (o.type == Obstacle::Type::box) {
      box_prism(at.x(), at.y(), o.size.x(), o.size.y(), o.yaw, 0.0, h, top);
    } else if (o.type == Obstacle::Type::cylinder) {
      cylinder(at.x(), at.y(), o.radius, 0.0, h, top);
    } else {
      for (const Box2& w : wall_boxes(o))
        box_prism(w.center.x(), w.center.y(), w.size.x(), w.size.y(), w.yaw, 0.0, h, top);
    }
  };
  for (std::size_t k = 0; k < sc.obstacles.size(); ++k) {
    if (k >= first_map)
      glColor3ub(88, 92, 98);
    else
      glColor3ub(150, 154, 160);
    draw_obstacle(sc.obstacles[k], sc.obstacles[k].center, kObstacleHeight);
  }
  glColor3ub(235, 160, 30);
  for (std::size_t k = 0; k < sc.movers.size() && k < f.movers.size(); ++k)
    draw_obstacle(sc.movers[k].shape, f.movers[k], kMoverHeight);
  // robots: the URDF's collision box on its wheels, a white heading mark on top
  const double r = rm.params.wheel_radius;
  for (std::size_t i = 0; i < f.poses.size(); ++i) {
    const Vec3<double>& q = f.poses[i];
    glColor3ub(40, 40, 44);
    if (!top)
      for (double sx : {1.0, -1.0})
        for (double sy : {1.0, -1.0}) wheel(q, sx * rm.params.l_x, sy * rm.params.l_y, r, 0.05);
    set_color(robot_color(i));
    box_prism(q(0), q(1), rm.length, rm.width, q(2), top ? 0.02 : r, top ? 0.02 : r + rm.height, top);
    if (top) {
      // the wheels seen from above, at the chassis' corners
      glColor3ub(40, 40, 44);
      const double c = std::cos(q(2)), s = std::sin(q(2));
      for (double sx : {1.0, -1.0})
        for (double sy : {1.0, -1.0}) {
          const double wx = sx * rm.params.l_x, wy = sy * rm.params.l_y;
          box_prism(q(0) + c * wx - s * wy, q(1) + s * wx + c * wy, 2 * r, 0.05, q(2), 0.03, 0.03, true);
        }
    }
    lighting(false);
    glColor3ub(255, 255, 255);
    const double c = std::cos(q(2)), s = std::sin(q(2)), L = rm.length,
                 zt = top ? 0.04 : r + rm.height + 0.003;
    glBegin(GL_TRIANGLES);
    glVertex3d(q(0) + c * 0.38 * L, q(1) + s * 0.38 * L, zt);
    glVertex3d(q(0) + c * 0.12 * L - s * 0.2 * rm.width, q(1) + s * 0.12 * L + c * 0.2 * rm.width, zt);
    glVertex3d(q(0) + c * 0.12 * L + s * 0.2 * rm.width, q(1) + s * 0.12 * L - c * 0.2 * rm.width, zt);
    glEnd();
    lighting(true);
  }
  // the force on the operator's hand (F_master, leader body frame) at the leader, 0.15 m per newton
  if (!f.poses.empty() && f.force_B.norm() > 0.05) {
    lighting(false);
    const Vec3<double>& q = f.poses[0];
    const double c = std::cos(q(2)), s = std::sin(q(2));
    const V2 F_W(c * f.force_B.x() - s * f.force_B.y(), s * f.force_B.x() + c * f.force_B.y());
    glColor3ub(200, 20, 60);
    glLineWidth(3.0f);
    arrow(q.head<2>(), q.head<2>() + 0.15 * F_W, top ? 0.06 : r + rm.height + 0.05, 0.15);
  }
  glDisable(GL_LIGHTING);
  glFinish();
  // flip to row 0 at the top
  rgba_.resize(impl_->buffer.size());
  const std::size_t stride = std::size_t(w_) * 4;
  for (int row = 0; row < h_; ++row)
    std::copy_n(impl_->buffer.data() + std::size_t(h_ - 1 - row) * stride, stride,
                rgba_.data() + std::size_t(row) * stride);
  return rgba_;
}

std::array<int, 2> Renderer::to_pixel(const V2& p) const {
  const double aspect = double(w_) / double(h_);
  const double u = (p.x() - (cx_ - half_ * aspect)) / (2 * half_ * aspect);
  const double v = (p.y() - (cy_ - half_)) / (2 * half_);
  return {int(std::floor(u * w_)), int(std::floor((1.0 - v) * h_))};
}

void Renderer::write_png(const std::string& path) const {
  FILE* fp = std::fopen(path.c_str(), "wb");
  if (!fp) throw Error("cannot write " + path);
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  if (!png || !info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    std::fclose(fp);
    throw Error("libpng failed writing " + path);
  }
  png_init_io(png, fp);
  png_set_IHDR(png, info, png_uint_32(w_), png_uint_32(h_), 8, PNG_COLOR_TYPE_RGBA, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int r = 0; r < h_; ++r) png_write_row(png, rgba_.data() + std::size_t(r) * std::size_t(w_) * 4);
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  std::fclose(fp);
}

}  // namespace imavm::sim
