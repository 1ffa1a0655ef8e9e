// Site maps in the ROS map_server format (sim/imavm_sim/occupancy_map.hpp): the occupied cells as
// boxes, PGM and PNG alike, bad maps as clear errors, and the shipped maps in closed loop.
#include <gtest/gtest.h>
#include <png.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "imavm_sim/occupancy_map.hpp"
#include "imavm_sim/physics_world.hpp"
#include "imavm_sim/robot_model.hpp"
#include "imavm_sim/runner.hpp"
#include "imavm_sim/scenario.hpp"
#include "sim/sim_fixture.hpp"
#include "test_files.hpp"

namespace fs = std::filesystem;
using namespace imavm::sim;

namespace {

using imavm::test::kParams;
using imavm::test::kSource;

using imavm::test::scratch;

/// Grey pixels, first row the top, as map_server's images are.
struct Image {
  long w, h;
  std::vector<std::uint8_t> v;
};

void write_pgm(const fs::path& f, const Image& img) {
  std::ofstream o(f, std::ios::binary);
  o << "P5\n# test\n" << img.w << " " << img.h << "\n255\n";
  o.write(reinterpret_cast<const char*>(img.v.data()), std::streamsize(img.v.size()));
}

void write_png(const fs::path& f, const Image& img) {
  std::FILE* fp = std::fopen(f.c_str(), "wb");
  ASSERT_NE(fp, nullptr);
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  png_init_io(png, fp);
  png_set_IHDR(png, info, png_uint_32(img.w), png_uint_32(img.h), 8, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (long y = 0; y < img.h; ++y) png_write_row(png, const_cast<png_bytep>(img.v.data() + y * img.w));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  std::fclose(fp);
}

void write_map_yaml(const fs::path& f, const std::string& image, const std::string& extra = "") {
  std::ofstream(f) << "image: " << image << "\nresolution: 0.1\norigin: [-1.5, 2.0, 0.0]\nnegate: 0\n"
                   << "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
                   << extra;
}

OccupancyMap read_map(const fs::path& yaml) {
  const Reader r{"scenario.yaml"};
  return read_occupancy_map(yaml.string(), r, YAML::Node(YAML::NodeType::Null));
}

}  // namespace

// Over 150 seeded random images (free, occupied and unknown grey, blobs and noise, up to 80 x 60),
// PGM and PNG alike: a cell is occupied exactly when map_server calls it occupied or unknown, and
// the boxes cover every occupied cell once and no free cell (each cell centre lies in exactly one
// box or in none), in the world frame of the map's origin.
TEST(Map, TheBoxesCoverExactlyTheOccupiedCells) {
  const fs::path dir = scratch("map_boxes");
  std::mt19937_64 rng(17);
  std::uniform_int_distribution<int> pick(0, 9);
  for (int trial = 0; trial < 150; ++trial) {
    Image img{1 + long(rng() % 80), 1 + long(rng() % 60), {}};
    img.v.resize(std::size_t(img.w * img.h));
    const int style = trial % 3;
    for (long y = 0; y < img.h; ++y)
      for (long x = 0; x < img.w; ++x) {
        const int k = pick(rng);
        std::uint8_t p = 254;                                      // free
        if (style == 0) p = k < 3 ? 0 : (k < 4 ? 205 : 254);       // noise, a tenth unknown
        if (style == 1) p = ((x / 7 + y / 5) % 3 == 0) ? 0 : 254;  // blocks
        if (style == 2) p = std::uint8_t(25 * k);                  // every grey
        img.v[std::size_t(y * img.w + x)] = p;
      }
    const bool png = trial % 2 == 1;
    const fs::path image = dir / (png ? "m.png" : "m.pgm");
    png ? write_png(image, img) : write_pgm(image, img);
    write_map_yaml(dir / "m.yaml", image.filename().string());
    const OccupancyMap m = read_map(dir / "m.yaml");
    ASSERT_EQ(m.width, img.w);
    ASSERT_EQ(m.height, img.h);
    const std::vector<Obstacle> boxes = m.boxes();
    long occupied = 0;
    for (long y = 0; y < img.h; ++y)
      for (long x = 0; x < img.w; ++x) {
        const double occ = 1.0 - img.v[std::size_t(y * img.w + x)] / 255.0;
        const bool want = !(occ < 0.196);  // occupied or unknown
        const long row = img.h - 1 - y;    // the image's first row is the map's top
        ASSERT_EQ(m.occupied_cell(x, row), want) << "trial " << trial << " cell " << x << ", " << y;
        occupied += want;
        const V2 c(-1.5 + 0.1 * (double(x) + 0.5), 2.0 + 0.1 * (double(row) + 0.5));
        int in = 0;
        for (const Obstacle& b : boxes)
          in += std::abs(c.x() - b.center.x()) < 0.5 * b.size.x() &&
                std::abs(c.y() - b.center.y()) < 0.5 * b.size.y();
        ASSERT_EQ(in, want ? 1 : 0) << "trial " << trial << " cell " << x << ", " << y;
      }
    double area = 0;
    for (const Obstacle& b : boxes) area += b.size.x() * b.size.y();
    EXPECT_NEAR(area, 0.01 * double(occupied), 1e-9);
    if (style == 1) {
      EXPECT_LT(boxes.size(), std::size_t(occupied) / 4 + 2) << "blocks merge into few boxes";
    }
  }
}

// Bad maps are input errors naming the file and the key, exit 2, nothing written.
TEST(Map, BadMapsAreExit2NamingTheKeyAndWriteNothing) {
  const fs::path dir = scratch("map_bad");
  Image ok{40, 30, std::vector<std::uint8_t>(1200, 254)};
  for (long x = 0; x < 40; ++x) ok.v[std::size_t(x)] = 0;  // the top row occupied
  write_pgm(dir / "ok.pgm", ok);
  std::ofstream(dir / "text.pgm") << "hello";
  {
    std::ofstream big(dir / "big.pgm", std::ios::binary);
    big << "P5\n5000 5000\n255\n";
  }
  struct Case {
    std::string name, map_yaml, scenario_extra, message;
  };
  const std::vector<Case> cases{
      {"missing_image", "image: none.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n", "",
       "none.pgm' does not exist"},
      {"bad_resolution", "image: ok.pgm\nresolution: 0\norigin: [0, 0, 0]\n", "",
       "m.yaml:2:13: resolution: 0 is out of range (allowed: [0.001, 10] m)"},
      {"thresholds", "image: ok.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nfree_thresh: 0.7\n", "",
       "free_thresh: must be below occupied_thresh"},
      {"unknown_key", "image: ok.pgm\nresolution: 0.1\norigin: [0, 0, 0]\ncolour: red\n", "",
       "colour: unknown key 'colour'"},
      {"not_an_image", "image: text.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n", "",
       "is neither a PGM (P5, P2) nor a PNG image"},
      {"too_big", "image: big.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n", "",
       "is too large a map (allowed: at most"},
      {"start_occupied", "image: ok.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n",
       "formation: {leader: {pose: [2.0, 2.95, 0]}, followers: []}\n",
       "formation.leader.pose: the robot would start inside an occupied cell of world.map"},
      {"goal_occupied", "image: ok.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n",
       "formation: {leader: {pose: [2.0, 1.0, 0]}, followers: []}\ngoal: {position: [3.0, 2.95]}\n",
       "goal.position: inside an occupied cell of world.map"},
  };
  for (const Case& c : cases) {
    std::ofstream(dir / "m.yaml") << c.map_yaml;
    std::ofstream(dir / "s.yaml") << "name: s\nworld: {map: m.yaml}\n" << c.scenario_extra;
    const fs::path out = dir / ("out_" + c.name);
    const imavm::test::Proc p = imavm::test::sh(std::string(IMAVM_SIM_EXE) + " --quiet --out " +
                                                out.string() + " " + (dir / "s.yaml").string());
    EXPECT_EQ(p.code, 2) << c.name << ": " << p.out;
    EXPECT_NE(p.out.find(c.message), std::string::npos) << c.name << ": got\n"
                                                        << p.out << "expected\n"
                                                        << c.message;
    EXPECT_FALSE(fs::exists(out)) << c.name << ": wrote output";
  }
}

// The shipped office map in the world: a LiDAR in the corridor sees its walls where the map has
// them (the corridor's faces 1.125 m either side of its centre line, the end wall ahead).
TEST(Map, TheLidarSeesTheMapsWalls) {
  const Scenario sc = load_scenario(kSource + "/config/scenarios/office.yaml", {}, kParams);
  EXPECT_EQ(sc.map_file, fs::path(kSource + "/config/maps/office.yaml").lexically_normal().string());
  ASSERT_GT(sc.map_boxes, 10u);
  EXPECT_EQ(sc.map_boxes, sc.obstacles.size());
  const RobotModel robot = load_robot_model(sc.robot);
  PhysicsWorld world(sc, robot, PlantSpec{});
  imavm::Pose2<double> p;
  p.p_W = V2(4.5, 10.0);  // between two doors
  p.theta = 0.5 * 3.14159265358979;
  world.add_robot(p);
  LidarSpec spec;
  spec.beams = 4;
  spec.fov = 2 * 3.14159265358979;
  spec.noise = 0.0;
  spec.range = 30.0;
  std::mt19937_64 rng(1);
  std::vector<double> r;
  world.scan(0, spec, rng, r);
  // beams at -pi, -pi/2, 0, pi/2 of the body (+y): back (down), right (+x, along the corridor),
  // ahead (up), left (-x)
  EXPECT_NEAR(r[2], 11.2 - 0.075 - 10.0, 0.051);  // the corridor's upper face, to the cell
  EXPECT_NEAR(r[0], 10.0 - 8.8 - 0.075, 0.051);   // its lower face
  EXPECT_NEAR(r[1], 29.9 - 0.075 - 4.5, 0.051);   // the end wall east
  EXPECT_NEAR(r[3], 4.5 - 0.1 - 0.075, 0.051);    // the outer wall west
}

// The shipped warehouse in closed loop: the formation goes from the west cross aisle down an aisle,
// through the cut in the racks and out by the east cross aisle to the goal, touching nothing.
TEST(Map, TheWarehouseRunsToTheGoalWithoutContact) {
  const Scenario sc = load_scenario(kSource + "/config/scenarios/warehouse.yaml", {}, kParams);
  RunOptions opt;
  opt.write = false;
  const RunSummary s = run_scenario(sc, opt);
  EXPECT_TRUE(s.success);
  EXPECT_EQ(s.collisions, 0);
  EXPECT_GT(s.min_clearance_m, 0.0);
}
