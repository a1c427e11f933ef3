// Map files: round trips in every encoding, the three shared maps, and every malformed case.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>

#include "tools/sim/map_io.hpp"

using namespace aware::sim;

namespace {

std::string tmp(const std::string& name) { return "/tmp/aware_test_map_io_" + name; }

Points random_points(std::size_t n) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-100.0f, 100.0f);
  Points p;
  for (std::size_t i = 0; i < n; ++i) p.emplace_back(u(rng), u(rng), u(rng));
  return p;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

// Loading must fail with a message that names the file and contains `what`.
void expect_error(const std::string& path, const std::string& what) {
  MapCloud c;
  std::string error;
  INFO(path);
  REQUIRE_FALSE(load_map(path, &c, &error));
  INFO(error);
  CHECK(error.find(path) == 0);
  CHECK(error.find(what) != std::string::npos);
  CHECK(error.find('\n') == std::string::npos);
  CHECK(c.points.empty());
}

const char* kHeader =
    "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\n"
    "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\n";

}  // namespace

TEST_CASE("every PCD and PLY encoding round-trips exactly", "[sim][map_io]") {
  const Points pts = random_points(5000);
  struct Case {
    const char* file;
    bool pcd;
    PcdEncoding pe;
    PlyEncoding ye;
  };
  const Case cases[] = {{"a.pcd", true, PcdEncoding::kAscii, {}},
                        {"b.pcd", true, PcdEncoding::kBinary, {}},
                        {"c.pcd", true, PcdEncoding::kBinaryCompressed, {}},
                        {"d.ply", false, {}, PlyEncoding::kAscii},
                        {"e.ply", false, {}, PlyEncoding::kBinaryLittleEndian}};
  for (const auto& c : cases) {
    const std::string path = tmp(c.file);
    std::string error;
    REQUIRE((c.pcd ? write_pcd(path, pts, c.pe, &error) : write_ply(path, pts, c.ye, &error)));
    MapCloud back;
    const bool ok = load_map(path, &back, &error);
    INFO(path << ": " << error);
    REQUIRE(ok);
    REQUIRE(back.points.size() == pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) REQUIRE(back.points[i] == pts[i]);
  }
}

TEST_CASE("non-finite points are dropped and counted", "[sim][map_io]") {
  const std::string path = tmp("nan.pcd");
  write_text(path, std::string(kHeader) + "DATA ascii\n1 2 3\nnan 0 0\n");
  MapCloud c;
  std::string error;
  REQUIRE(load_map(path, &c, &error));
  CHECK(c.points.size() == 1);
  CHECK(c.dropped_nonfinite == 1);
}

TEST_CASE("PCD fields beyond xyz, other types and counts are read", "[sim][map_io]") {
  const std::string path = tmp("fields.pcd");
  // x as double, y as int16, z as float, plus an rgb field with count 3 in between.
  std::string text =
      "VERSION 0.7\nFIELDS x rgb y z\nSIZE 8 1 2 4\nTYPE F U I F\nCOUNT 1 3 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary\n";
  const double x = 1.5;
  const unsigned char rgb[3] = {1, 2, 3};
  const std::int16_t y = -7;
  const float z = 2.25f;
  text.append(reinterpret_cast<const char*>(&x), 8);
  text.append(reinterpret_cast<const char*>(rgb), 3);
  text.append(reinterpret_cast<const char*>(&y), 2);
  text.append(reinterpret_cast<const char*>(&z), 4);
  write_text(path, text);
  MapCloud c;
  std::string error;
  REQUIRE(load_map(path, &c, &error));
  REQUIRE(c.points.size() == 1);
  CHECK(c.points[0] == Eigen::Vector3f(1.5f, -7.0f, 2.25f));
}

TEST_CASE("malformed map files fail with one line naming the file and the problem", "[sim][map_io][fault]") {
  const Points pts = random_points(1000);
  std::string error;
  // Truncated binary and compressed data.
  REQUIRE(write_pcd(tmp("full.pcd"), pts, PcdEncoding::kBinary, &error));
  {
    std::ifstream in(tmp("full.pcd"), std::ios::binary);
    std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    write_text(tmp("trunc.pcd"), all.substr(0, all.size() - 100));
  }
  expect_error(tmp("trunc.pcd"), "truncated");
  REQUIRE(write_pcd(tmp("fullc.pcd"), pts, PcdEncoding::kBinaryCompressed, &error));
  {
    std::ifstream in(tmp("fullc.pcd"), std::ios::binary);
    std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    write_text(tmp("truncc.pcd"), all.substr(0, all.size() - 50));
    // Corrupt LZF: flip bytes in the middle of the compressed block.
    std::string bad = all;
    for (std::size_t i = bad.size() / 2; i < bad.size() / 2 + 64; ++i) bad[i] = static_cast<char>(0xFF);
    write_text(tmp("corrupt.pcd"), bad);
  }
  expect_error(tmp("truncc.pcd"), "truncated");
  expect_error(tmp("corrupt.pcd"), "corrupt");
  // Counts that disagree.
  write_text(tmp("counts.pcd"), "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n");
  expect_error(tmp("counts.pcd"), "disagrees");
  write_text(tmp("sizes.pcd"), "FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  expect_error(tmp("sizes.pcd"), "disagree");
  write_text(tmp("tokens.pcd"), std::string(kHeader) + "DATA ascii\n1 2 3\n4 5\n");
  expect_error(tmp("tokens.pcd"), "has 2 values");
  write_text(tmp("short.pcd"), std::string(kHeader) + "DATA ascii\n1 2 3\n");
  expect_error(tmp("short.pcd"), "truncated");
  write_text(tmp("text.pcd"), std::string(kHeader) + "DATA ascii\n1 2 3\n4 five 6\n");
  expect_error(tmp("text.pcd"), "not a number");
  // Unsupported fields, types and encodings.
  write_text(tmp("half.pcd"), "FIELDS x y z\nSIZE 2 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA binary\n012345678901");
  expect_error(tmp("half.pcd"), "unsupported type F2");
  write_text(tmp("noz.pcd"), "FIELDS x y intensity\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  expect_error(tmp("noz.pcd"), "no 'z' field");
  write_text(tmp("enc.pcd"), "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA binary_zstd\n");
  expect_error(tmp("enc.pcd"), "unsupported DATA encoding");
  write_text(tmp("nodata.pcd"), "FIELDS x y z\nSIZE 4 4 4\n");
  expect_error(tmp("nodata.pcd"), "DATA");
  // PLY.
  write_text(tmp("be.ply"), "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                            "property float z\nend_header\n012345678901");
  expect_error(tmp("be.ply"), "binary_big_endian");
  write_text(tmp("list.ply"), "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                              "property float z\nproperty list uchar int idx\nend_header\n1 2 3 0\n");
  expect_error(tmp("list.ply"), "list property");
  write_text(tmp("notply.ply"), "plx\nformat ascii 1.0\n");
  expect_error(tmp("notply.ply"), "not a PLY file");
  REQUIRE(write_ply(tmp("full.ply"), pts, PlyEncoding::kBinaryLittleEndian, &error));
  {
    std::ifstream in(tmp("full.ply"), std::ios::binary);
    std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    write_text(tmp("trunc.ply"), all.substr(0, all.size() - 7));
  }
  expect_error(tmp("trunc.ply"), "truncated");
  write_text(tmp("noend.ply"), "ply\nformat ascii 1.0\nelement vertex 1\n");
  expect_error(tmp("noend.ply"), "end_header");
  // Files that are not there or not maps.
  expect_error(tmp("missing.pcd"), "cannot open");
  write_text(tmp("map.xyz"), "1 2 3\n");
  expect_error(tmp("map.xyz"), "unknown map format");
}

TEST_CASE("crafted headers cannot make a loader allocate what the file does not hold", "[sim][map_io][fault]") {
  // Each of these aborted or crashed a loader that trusted the header's counts (issue: hostile input).
  const std::string xyz = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n";
  write_text(tmp("huge_ascii.pcd"), xyz + "WIDTH 999999999999\nPOINTS 999999999999\nDATA ascii\n1 2 3\n");
  expect_error(tmp("huge_ascii.pcd"), "truncated");
  write_text(tmp("huge_binary.pcd"), xyz + "WIDTH 999999999999\nPOINTS 999999999999\nDATA binary\n0123456789ab");
  expect_error(tmp("huge_binary.pcd"), "truncated");
  // WIDTH x HEIGHT and POINTS x record size that wrap around 2^64 (to a small or zero product).
  write_text(tmp("wrap_wh.pcd"), xyz + "WIDTH 999999999999\nHEIGHT 999999999999\nDATA binary\n");
  expect_error(tmp("wrap_wh.pcd"), "overflows");
  write_text(tmp("wrap_rec.pcd"), "FIELDS x y z w\nSIZE 4 4 4 8\nTYPE F F F F\nCOUNT 1 1 1 999999999999\n"
                                  "WIDTH 999999999999\nPOINTS 999999999999\nDATA binary\n");
  expect_error(tmp("wrap_rec.pcd"), "overflows");
  // A field COUNT larger than the file: the buffer for one ascii record is refused.
  write_text(tmp("count_ascii.pcd"), "FIELDS x y z w\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 999999999999\n"
                                     "WIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3 4\n");
  expect_error(tmp("count_ascii.pcd"), "cannot fit");
  // A few bytes of "compressed" data that claim 4 GB raw.
  std::string tiny = xyz + "WIDTH 357913941\nPOINTS 357913941\nDATA binary_compressed\n";
  const std::uint32_t sizes[2] = {8u, 357913941u * 12u};
  tiny.append(reinterpret_cast<const char*>(sizes), 8);
  tiny.append("\x01\x00\x00\x00\x00\x00\x00\x00", 8);
  write_text(tmp("bomb.pcd"), tiny);
  expect_error(tmp("bomb.pcd"), "LZF decodes at most");
  // PLY: a vertex count the file cannot hold, a skipped element larger than the file.
  const std::string ply = "ply\nformat binary_little_endian 1.0\n";
  const std::string props = "property float x\nproperty float y\nproperty float z\n";
  write_text(tmp("huge.ply"), ply + "element vertex 999999999999\n" + props + "end_header\n0123456789ab");
  expect_error(tmp("huge.ply"), "truncated");
  std::string wide = ply + "element face 999999999999\n";
  for (int i = 0; i < 40; ++i) wide += "property double p" + std::to_string(i) + "\n";
  write_text(tmp("wrap.ply"), wide + "element vertex 1\n" + props + "end_header\n0123456789ab");
  expect_error(tmp("wrap.ply"), "truncated");
  write_text(tmp("huge_ascii.ply"), "ply\nformat ascii 1.0\nelement vertex 999999999999\n" + props + "end_header\n1 2 3\n");
  expect_error(tmp("huge_ascii.ply"), "truncated");
  // Nothing usable: every point non-finite or absurdly far.
  write_text(tmp("allnan.pcd"), xyz + "WIDTH 2\nPOINTS 2\nDATA ascii\nnan 0 0\n0 inf 0\n");
  expect_error(tmp("allnan.pcd"), "no usable point (2 non-finite, 0 beyond 1e6 m)");
}

TEST_CASE("points beyond 1e6 m are counted and skipped, not loaded", "[sim][map_io]") {
  write_text(tmp("far.pcd"), "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nPOINTS 3\nDATA ascii\n"
                             "1 2 3\n4e6 0 0\n0 0 -2e7\n");
  MapCloud c;
  std::string error;
  REQUIRE(load_map(tmp("far.pcd"), &c, &error));
  CHECK(c.points.size() == 1);
  CHECK(c.dropped_far == 2);
  CHECK(c.dropped_nonfinite == 0);
}

#ifdef AWARE_SHARED_DIR
TEST_CASE("the three shared real maps load in their three encodings", "[sim][map_io]") {
  struct Map {
    const char* file;
    std::size_t points;
  };
  const Map maps[] = {{"mine_drift_jinchuan.pcd", 239171},
                      {"subt_urban_lower_floor_5cm.pcd", 259086},
                      {"livox_hall_corridor_surf.pcd", 91531}};
  for (const auto& m : maps) {
    MapCloud c;
    std::string error;
    const std::string path = std::string(AWARE_SHARED_DIR) + "/maps/" + m.file;
    const bool ok = load_map(path, &c, &error);
    INFO(path << ": " << error);
    REQUIRE(ok);
    CHECK(c.points.size() + c.dropped_nonfinite == m.points);
    Eigen::Vector3f lo = c.points[0], hi = c.points[0];
    for (const auto& p : c.points) {
      REQUIRE(p.allFinite());
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    // Extents as the maps' README states them (within a few metres: stray points).
    const Eigen::Vector3f ext = hi - lo;
    CHECK(ext.maxCoeff() > 50.0f);
    CHECK(ext.maxCoeff() < 300.0f);
  }
}
#endif
