#include "imavm_sim/occupancy_map.hpp"

#include <png.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>

namespace fs = std::filesystem;

namespace imavm::sim {

namespace {

/// A grey image, row 0 the top row as in the file; values 0..255.
struct Grey {
  long width = 0, height = 0;
  std::vector<std::uint8_t> v;
};

[[noreturn]] void image_error(const std::string& image, const std::string& what) {
  throw InputError(image + ": " + what);
}

void check_size(const std::string& image, long w, long h) {
  if (w <= 0 || h <= 0) image_error(image, "the image has no cells");
  if (w > kMaxMapCells / h)
    image_error(image, std::to_string(w) + " x " + std::to_string(h) +
                           " cells is too large a map (allowed: at most " + std::to_string(kMaxMapCells) +
                           " cells, e.g. 4096 x 4096)");
}

/// PGM, binary (P5) or plain (P2), maxval up to 65535 (scaled to 0..255).
Grey read_pgm(const std::string& image, const std::string& bytes) {
  std::size_t pos = 2;
  auto token = [&]() -> long {
    while (pos < bytes.size()) {
      if (bytes[pos] == '#') {
        while (pos < bytes.size() && bytes[pos] != '\n') ++pos;
      } else if (std::isspace(static_cast<unsigned char>(bytes[pos]))) {
        ++pos;
      } else {
        break;
      }
    }
    const std::size_t start = pos;
    while (pos < bytes.size() && std::isdigit(static_cast<unsigned char>(bytes[pos]))) ++pos;
    if (pos == start || pos - start > 9) image_error(image, "a malformed PGM header");
    return std::stol(bytes.substr(start, pos - start));
  };
  const bool binary = bytes[1] == '5';
  Grey g;
  g.width = token();
  g.height = token();
  const long maxval = token();
  if (maxval < 1 || maxval > 65535) image_error(image, "a PGM maxval out of range (allowed: 1..65535)");
  check_size(image, g.width, g.height);
  const std::size_t n = std::size_t(g.width * g.height);
  g.v.resize(n);
  if (binary) {
    ++pos;  // the single white space after maxval
    const std::size_t per = maxval > 255 ? 2 : 1;
    if (bytes.size() < pos + n * per)
      image_error(image, "the PGM data is shorter than its header's " + std::to_string(g.width) + " x " +
                             std::to_string(g.height) + " cells");
    for (std::size_t k = 0; k < n; ++k) {
      const long raw = per == 1 ? long(std::uint8_t(bytes[pos + k]))
                                : (long(std::uint8_t(bytes[pos + 2 * k])) << 8) |
                                      long(std::uint8_t(bytes[pos + 2 * k + 1]));
      g.v[k] = std::uint8_t(std::lround(255.0 * double(std::min(raw, maxval)) / double(maxval)));
    }
  } else {
    for (std::size_t k = 0; k < n; ++k) {
      const long raw = token();
      g.v[k] = std::uint8_t(std::lround(255.0 * double(std::min(raw, maxval)) / double(maxval)));
    }
  }
  return g;
}

/// PNG of any colour type, as luminance (alpha ignored), through libpng.
Grey read_png(const std::string& image) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(image.c_str(), "rb"), &std::fclose);
  if (!f) image_error(image, "cannot read the image");
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) image_error(image, "cannot read the image (libpng)");
  // everything a libpng error's longjmp may cross is declared before setjmp
  Grey g;
  std::vector<png_bytep> rows;
  std::vector<png_byte> data;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    image_error(image, "not a valid PNG image");
  }
  png_init_io(png, f.get());
  png_read_info(png, info);
  const long w = long(png_get_image_width(png, info)), h = long(png_get_image_height(png, info));
  if (w <= 0 || h <= 0 || w > kMaxMapCells / std::max(1L, h)) {
    png_destroy_read_struct(&png, &info, nullptr);
    check_size(image, w, h);
  }
  png_set_strip_16(png);
  png_set_palette_to_rgb(png);
  png_set_expand_gray_1_2_4_to_8(png);
  png_set_strip_alpha(png);
  png_set_rgb_to_gray_fixed(png, 1, -1, -1);
  png_read_update_info(png, info);
  const std::size_t stride = png_get_rowbytes(png, info);
  data.resize(stride * std::size_t(h));
  rows.resize(std::size_t(h));
  for (long y = 0; y < h; ++y) rows[std::size_t(y)] = data.data() + std::size_t(y) * stride;
  png_read_image(png, rows.data());
  const int channels = png_get_channels(png, info);
  png_destroy_read_struct(&png, &info, nullptr);
  g.width = w;
  g.height = h;
  g.v.resize(std::size_t(w * h));
  for (long y = 0; y < h; ++y)
    for (long x = 0; x < w; ++x)
      g.v[std::size_t(y * w + x)] = data[std::size_t(y) * stride + std::size_t(x * channels)];
  return g;
}

}  // namespace

bool OccupancyMap::cell_of(const V2& p, long& col, long& row) const {
  const V2 q = rotation(origin_yaw).transpose() * (p - origin);
  col = long(std::floor(q.x() / resolution));
  row = long(std::floor(q.y() / resolution));
  return col >= 0 && row >= 0 && col < width && row < height;
}

bool OccupancyMap::free_within(const V2& p, double r) const {
  const V2 q = rotation(origin_yaw).transpose() * (p - origin);
  const long c0 = long(std::floor((q.x() - r) / resolution)), c1 = long(std::floor((q.x() + r) / resolution));
  const long r0 = long(std::floor((q.y() - r) / resolution)), r1 = long(std::floor((q.y() + r) / resolution));
  if (c0 < 0 || r0 < 0 || c1 >= width || r1 >= height) return false;
  for (long row = r0; row <= r1; ++row) {
    const double dy = std::max({resolution * double(row) - q.y(), 0.0, q.y() - resolution * double(row + 1)});
    for (long col = c0; col <= c1; ++col) {
      const double dx =
          std::max({resolution * double(col) - q.x(), 0.0, q.x() - resolution * double(col + 1)});
      if (dx * dx + dy * dy <= r * r && occupied_cell(col, row)) return false;
    }
  }
  return true;
}

V2 OccupancyMap::point_at(double u, double v) const {
  return origin + rotation(origin_yaw) * V2(u * double(width) * resolution, v * double(height) * resolution);
}

std::vector<Obstacle> OccupancyMap::boxes() const {
  // each row's runs of occupied cells; a run repeated by the rows above grows into one box
  struct Open {
    long row0;
  };
  std::map<std::pair<long, long>, Open> open;  // (first col, end col) -> the row it began
  std::vector<Obstacle> out;
  const Mat2<double> R = rotation(origin_yaw);
  auto close = [&](long c0, long c1, long r0, long r1) {
    Obstacle o;
    o.type = Obstacle::Type::box;
    const V2 local(0.5 * double(c0 + c1) * resolution, 0.5 * double(r0 + r1) * resolution);
    o.center = origin + R * local;
    o.size = V2(double(c1 - c0) * resolution, double(r1 - r0) * resolution);
    o.yaw = origin_yaw;
    out.push_back(o);
  };
  for (long r = 0; r <= height; ++r) {
    std::map<std::pair<long, long>, Open> next;
    if (r < height) {
      for (long c = 0; c < width;) {
        if (!occupied_cell(c, r)) {
          ++c;
          continue;
        }
        long e = c;
        while (e < width && occupied_cell(e, r)) ++e;
        const auto key = std::make_pair(c, e);
        const auto it = open.find(key);
        next[key] = it != open.end() ? it->second : Open{r};
        if (it != open.end()) open.erase(it);
        c = e;
      }
    }
    for (const auto& [key, o] : open) close(key.first, key.second, o.row0, r);
    open.swap(next);
  }
  return out;
}

OccupancyMap read_occupancy_map(const std::string& yaml_path, const Reader& r, const YAML::Node& at,
                                const std::string& key) {
  OccupancyMap m;
  m.yaml_file = yaml_path;
  if (!fs::is_regular_file(yaml_path)) r.fail(at, key, "file '" + yaml_path + "' does not exist");
  const YAML::Node root = load_file(yaml_path);
  const Reader mr{yaml_path};
  mr.map(root, "", {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"});
  for (const char* k : {"image", "resolution", "origin"})
    if (!root[k])
      mr.fail(root, "",
              std::string("missing key '") + k + "' (a map_server map needs image, resolution, origin)");
  const fs::path image = fs::path(yaml_path).parent_path() / mr.text(root["image"], "image");
  m.image_file = image.lexically_normal().string();
  m.resolution = mr.number(root["resolution"], "resolution", 0.001, 10.0, false, false, "m");
  const YAML::Node o = root["origin"];
  if (!o.IsSequence() || o.size() != 3) mr.fail(o, "origin", "expected [x, y, yaw]");
  m.origin = V2(mr.number(o[0], "origin[0]", -1e5, 1e5, false, false, "m"),
                mr.number(o[1], "origin[1]", -1e5, 1e5, false, false, "m"));
  m.origin_yaw = mr.number(o[2], "origin[2]", -10, 10, false, false, "rad");
  if (root["negate"]) m.negate = mr.integer(root["negate"], "negate", 0, 1) == 1;
  if (root["occupied_thresh"])
    m.occupied_thresh = mr.number(root["occupied_thresh"], "occupied_thresh", 0, 1, false, false);
  if (root["free_thresh"]) m.free_thresh = mr.number(root["free_thresh"], "free_thresh", 0, 1, false, false);
  if (!(m.free_thresh < m.occupied_thresh))
    mr.fail(root["free_thresh"] ? root["free_thresh"] : root, "free_thresh",
            "must be below occupied_thresh (" + std::to_string(m.occupied_thresh) + ")");
  if (root["mode"]) (void)mr.choice(root["mode"], "mode", {"trinary", "scale"});

  // the image
  std::error_code ec;
  if (!fs::is_regular_file(m.image_file, ec))
    mr.fail(root["image"], "image", "file '" + m.image_file + "' does not exist or is not a regular file");
  const auto size = fs::file_size(m.image_file, ec);
  if (ec) mr.fail(root["image"], "image", "cannot read '" + m.image_file + "'");
  if (long(size) > kMaxMapImageBytes)
    mr.fail(root["image"], "image",
            "'" + m.image_file + "' is " + std::to_string(size) + " bytes (allowed: at most " +
                std::to_string(kMaxMapImageBytes) + ")");
  std::string head(8, '\0');
  {
    std::ifstream in(m.image_file, std::ios::binary);
    in.read(head.data(), 8);
    head.resize(std::size_t(in.gcount()));
  }
  Grey g;
  if (head.size() >= 2 && head[0] == 'P' && (head[1] == '5' || head[1] == '2')) {
    std::ifstream in(m.image_file, std::ios::binary);
    std::string bytes(size, '\0');
    in.read(bytes.data(), std::streamsize(size));
    g = read_pgm(m.image_file, bytes);
  } else if (head.size() == 8 && png_sig_cmp(reinterpret_cast<png_const_bytep>(head.data()), 0, 8) == 0) {
    g = read_png(m.image_file);
  } else {
    mr.fail(root["image"], "image", "'" + m.image_file + "' is neither a PGM (P5, P2) nor a PNG image");
  }
  m.width = g.width;
  m.height = g.height;
  m.occupied.assign(std::size_t(m.width * m.height), 0);
  for (long y = 0; y < m.height; ++y)
    for (long x = 0; x < m.width; ++x) {
      const double p = double(g.v[std::size_t(y * m.width + x)]) / 255.0;
      const double occ = m.negate ? p : 1.0 - p;
      // map_server: above occupied_thresh occupied, below free_thresh free, else unknown (occupied here)
      const bool free = occ < m.free_thresh;
      m.occupied[std::size_t((m.height - 1 - y) * m.width + x)] = free ? 0 : 1;
    }
  return m;
}

}  // namespace imavm::sim
