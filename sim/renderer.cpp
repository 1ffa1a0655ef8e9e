#include "imavm_sim/renderer.hpp"
#include "imavm_sim/robot_model.hpp"

#include <GL/gl.h>
#include <GL/osmesa.h>
#include <png.h>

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
  std::string robot;                 // the URDF the footprint was read from
  V2 footprint = V2::Zero();         // its collision box [length, width] [m]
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
void box_prism(double cx, double cy, double lx, double ly, double yaw, double h, bool top_only) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  double px[4], py[4];
  const double u[4][2] = {{-lx / 2, -ly / 2}, {lx / 2, -ly / 2}, {lx / 2, ly / 2}, {-lx / 2, ly / 2}};
  for (int k = 0; k < 4; ++k) {
    px[k] = cx + c * u[k][0] - s * u[k][1];
    py[k] = cy + s * u[k][0] + c * u[k][1];
  }
  glBegin(GL_QUADS);
  for (int k = 0; k < 4; ++k) glVertex3d(px[k], py[k], h);
  glEnd();
  if (top_only) return;
  glBegin(GL_QUAD_STRIP);
  for (int k = 0; k <= 4; ++k) {
    glVertex3d(px[k % 4], py[k % 4], 0.0);
    glVertex3d(px[k % 4], py[k % 4], h);
  }
  glEnd();
}
void cylinder(double cx, double cy, double r, double h, bool top_only) {
  glBegin(GL_TRIANGLE_FAN);
  glVertex3d(cx, cy, h);
  for (int k = 0; k <= 32; ++k)
    glVertex3d(cx + r * std::cos(k * 2 * M_PI / 32), cy + r * std::sin(k * 2 * M_PI / 32), h);
  glEnd();
  if (top_only) return;
  glBegin(GL_QUAD_STRIP);
  for (int k = 0; k <= 32; ++k) {
    const double x = cx + r * std::cos(k * 2 * M_PI / 32), y = cy + r * std::sin(k * 2 * M_PI / 32);
    glVertex3d(x, y, 0.0);
    glVertex3d(x, y, h);
  }
  glEnd();
}
}  // namespace

const std::vector<std::uint8_t>& Renderer::render(const Scenario& sc, const Frame& f, View view) {
  // the robots drawn as the URDF's footprint, as the physics and the safety filter use it
  if (impl_->robot != sc.robot) {
    const RobotModel m = load_robot_model(sc.robot);
    impl_->footprint = V2(m.length, m.width);
    impl_->robot = sc.robot;
  }
  const V2 footprint = impl_->footprint;
  // window: everything (obstacles, trails) with a margin, aspect of the image
  double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
  auto grow = [&](double x, double y) {
    x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  };
  for (const auto& o : sc.obstacles) {
    if (o.type == Obstacle::Type::wall) {
      for (const auto& p : o.points) grow(p.x(), p.y());
    } else {
      const double r = o.type == Obstacle::Type::cylinder ? o.radius : 0.5 * o.size.norm();
      grow(o.center.x() - r, o.center.y() - r);
      grow(o.center.x() + r, o.center.y() + r);
    }
  }
  for (const auto& tr : f.trails)
    for (const auto& p : tr) grow(p.x(), p.y());
  for (const auto& q : f.poses) grow(q(0), q(1));
  if (sc.has_goal) grow(sc.goal.x(), sc.goal.y());
  const double aspect = double(w_) / double(h_);
  cx_ = 0.5 * (x0 + x1);
  cy_ = 0.5 * (y0 + y1);
  half_ = std::max(0.5 * (y1 - y0), 0.5 * (x1 - x0) / aspect) + 1.0;

  glViewport(0, 0, w_, h_);
  glClearColor(0.97f, 0.97f, 0.95f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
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
    glMatrixMode(GL_PROJECTION);
    const double n = 0.5, fw = n * 0.6;
    glFrustum(-fw * aspect, fw * aspect, -fw, fw, n, 200.0);
    glMatrixMode(GL_MODELVIEW);
    // camera behind-left of the scene, looking at its centre from above
    const double dist = 2.2 * half_ * std::max(1.0, aspect);
    glRotated(-55.0, 1, 0, 0);  // pitch down
    glRotated(30.0, 0, 0, 1);   // yaw around z
    glTranslated(-cx_ + 0.3 * dist, -cy_ + 0.8 * dist, -0.9 * dist);
  }
  // ground grid
  glColor3ub(220, 220, 215);
  glBegin(GL_LINES);
  for (double g = std::floor(x0) - 2; g <= x1 + 2; g += 1.0) {
    glVertex3d(g, y0 - 2, -0.001);
    glVertex3d(g, y1 + 2, -0.001);
  }
  for (double g = std::floor(y0) - 2; g <= y1 + 2; g += 1.0) {
    glVertex3d(x0 - 2, g, -0.001);
    glVertex3d(x1 + 2, g, -0.001);
  }
  glEnd();
  // obstacles
  glColor3ub(110, 110, 110);
  for (const auto& o : sc.obstacles) {
    if (o.type == Obstacle::Type::box) {
      box_prism(o.center.x(), o.center.y(), o.size.x(), o.size.y(), o.yaw, 0.5, top);
    } else if (o.type == Obstacle::Type::cylinder) {
      cylinder(o.center.x(), o.center.y(), o.radius, 0.5, top);
    } else {
      for (const Box2& w : wall_boxes(o))
        box_prism(w.center.x(), w.center.y(), w.size.x(), w.size.y(), w.yaw, 0.5, top);
    }
  }
  // the moving obstacles where they are
  glColor3ub(200, 60, 50);
  for (std::size_t k = 0; k < sc.movers.size() && k < f.movers.size(); ++k) {
    const Obstacle& o = sc.movers[k].shape;
    if (o.type == Obstacle::Type::box)
      box_prism(f.movers[k].x(), f.movers[k].y(), o.size.x(), o.size.y(), o.yaw, 0.5, top);
    else
      cylinder(f.movers[k].x(), f.movers[k].y(), o.radius, 0.5, top);
  }
  // trails and robots
  for (std::size_t i = 0; i < f.poses.size(); ++i) {
    const auto c = robot_color(i);
    glColor3ub(c[0], c[1], c[2]);
    glLineWidth(2.0f);
    glBegin(GL_LINE_STRIP);
    for (const auto& p : f.trails[i]) glVertex3d(p.x(), p.y(), 0.01);
    glEnd();
    box_prism(f.poses[i](0), f.poses[i](1), footprint.x(), footprint.y(), f.poses[i](2), 0.25, top);
  }
  glFinish();
  // flip to row 0 at the top
  rgba_.resize(impl_->buffer.size());
  const std::size_t stride = std::size_t(w_) * 4;
  for (int r = 0; r < h_; ++r)
    std::copy_n(impl_->buffer.data() + std::size_t(h_ - 1 - r) * stride, stride,
                rgba_.data() + std::size_t(r) * stride);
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
