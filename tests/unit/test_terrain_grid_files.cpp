// Grid output formats of DESIGN.md: PGM header and bytes, YAML fields, PNG structure.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <string>

#include "terraind/daemon/grid_files.hpp"
#include "terraind/pipeline/terrain/grid_image.hpp"

namespace {

using terraind::LabelGrid;
using terraind::Terrain;
namespace tt = terraind::terrain;

std::uint32_t be32(const std::uint8_t* p) {
  return (static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
         (static_cast<std::uint32_t>(p[2]) << 8) | p[3];
}

// A 3x3 grid with distinct labels so orientation errors show.
LabelGrid sample_grid() {
  LabelGrid g(terraind::GridGeometry{0.5, 3});
  g.at(0, 0) = Terrain::Street;    // smallest x, smallest y: image last row, first column
  g.at(2, 0) = Terrain::Rough;     // largest x, smallest y: last row, last column
  g.at(0, 2) = Terrain::Obstacle;  // smallest x, largest y: row 0, first column
  return g;
}

TEST(TerrainGridFiles, PgmHeaderAndRowOrder) {
  const auto pgm = tt::encode_pgm(sample_grid());
  const std::string header = "P5\n3 3\n255\n";
  ASSERT_EQ(pgm.size(), header.size() + 9);
  EXPECT_EQ(std::string(pgm.begin(), pgm.begin() + static_cast<long>(header.size())), header);
  const std::uint8_t* px = pgm.data() + header.size();
  // row 0 = largest y: obstacle at column 0
  EXPECT_EQ(px[0], 3);
  EXPECT_EQ(px[1], 0);
  // last row = smallest y: street at column 0, rough at column 2
  EXPECT_EQ(px[6], 1);
  EXPECT_EQ(px[8], 2);
  std::string err;
  const auto back = tt::decode_pgm(pgm.data(), pgm.size(), err);
  ASSERT_TRUE(back) << err;
  EXPECT_EQ(back->width, 3);
  EXPECT_EQ(back->pixels[6], 1);
}

TEST(TerrainGridFiles, PgmRejectsTruncatedRaster) {
  auto pgm = tt::encode_pgm(sample_grid());
  pgm.pop_back();
  std::string err;
  EXPECT_FALSE(tt::decode_pgm(pgm.data(), pgm.size(), err));
  EXPECT_NE(err.find("truncated"), std::string::npos);
}

TEST(TerrainGridFiles, YamlFields) {
  const std::string y = tt::encode_grid_yaml(sample_grid(), "000001.pgm");
  EXPECT_NE(y.find("image: 000001.pgm\n"), std::string::npos);
  EXPECT_NE(y.find("resolution: 0.5\n"), std::string::npos);
  // 3 cells of 0.5 m centred on the sensor: minimum corner at -0.75 m
  EXPECT_NE(y.find("origin: [-0.75, -0.75, 0.0]\n"), std::string::npos);
  EXPECT_NE(y.find("width: 3\n"), std::string::npos);
  EXPECT_NE(y.find("height: 3\n"), std::string::npos);
  EXPECT_NE(y.find("mode: raw\n"), std::string::npos);
  EXPECT_NE(y.find("labels: {0: unknown, 1: street, 2: rough, 3: obstacle}"), std::string::npos);
  std::string err;
  const auto m = tt::decode_grid_yaml(y, err);
  ASSERT_TRUE(m) << err;
  EXPECT_DOUBLE_EQ(m->origin_x_m, -0.75);
  EXPECT_DOUBLE_EQ(m->resolution_m, 0.5);
  EXPECT_EQ(m->image, "000001.pgm");
}

// The resolution and origin read back as the very doubles the grid was built with (a reader
// placing points on cells must draw the same borders), any cell size; the image name is
// quoted where YAML would read it otherwise; a corrupt value is refused.
TEST(TerrainGridFiles, YamlReadsBackExactlyAndQuotesWhatYamlWouldMisread) {
  for (const double cell : {0.51282, 0.5000000298013224, 0.1 + 0.2, 1.0 / 3.0}) {
    const terraind::LabelGrid g(terraind::GridGeometry::from_size(60.0, cell));
    std::string err;
    const auto m = tt::decode_grid_yaml(tt::encode_grid_yaml(g, "a.pgm"), err);
    ASSERT_TRUE(m) << err;
    EXPECT_EQ(m->resolution_m, g.geometry.cell_m) << cell;  // bit for bit
    EXPECT_EQ(m->origin_x_m, g.geometry.origin_m()) << cell;
  }
  EXPECT_NE(tt::encode_grid_yaml(sample_grid(), "a.pgm").find("resolution: 0.5\n"), std::string::npos);
  for (const std::string name : {"run: 1.pgm", "[x] #1.pgm", "say \"hi\".pgm", "-a.pgm"}) {
    const std::string y = tt::encode_grid_yaml(sample_grid(), name);
    EXPECT_EQ(y.rfind("image: \"", 0), 0U) << y;
    std::string err;
    const auto m = tt::decode_grid_yaml(y, err);
    ASSERT_TRUE(m) << err;
    EXPECT_EQ(m->image, name);
  }
  for (const char* bad : {"origin: [nan, nan, 0.0]", "origin: [-inf, -inf, 0.0]"}) {
    std::string y = tt::encode_grid_yaml(sample_grid(), "a.pgm");
    const auto at = y.find("origin:");
    y.replace(at, y.find('\n', at) - at, bad);
    std::string err;
    EXPECT_FALSE(tt::decode_grid_yaml(y, err)) << bad;
    EXPECT_NE(err.find("origin"), std::string::npos) << err;
  }
  {  // a yaw in the origin: a rotated map, not a grid in the sensor's axes
    std::string r = tt::encode_grid_yaml(sample_grid(), "a.pgm");
    r.replace(r.find(", 0.0]"), 6, ", 0.5]");
    std::string e;
    EXPECT_FALSE(tt::decode_grid_yaml(r, e));
  }
  {  // "P5117 117": no P5 magic followed by a space
    auto pgm = tt::encode_pgm(sample_grid());
    ASSERT_EQ(pgm[2], '\n');
    pgm.erase(pgm.begin() + 2);
    std::string e;
    EXPECT_FALSE(tt::decode_pgm(pgm.data(), pgm.size(), e));
    EXPECT_NE(e.find("magic"), std::string::npos) << e;
  }
  std::string y = tt::encode_grid_yaml(sample_grid(), "a.pgm");
  y.replace(y.find("resolution: 0.5"), 15, "resolution: inf");
  std::string err;
  EXPECT_FALSE(tt::decode_grid_yaml(y, err));
  EXPECT_NE(err.find("resolution"), std::string::npos) << err;
}

TEST(TerrainGridFiles, YamlBlockStyleOriginAndMissingKey) {
  std::string err;
  const auto m = tt::decode_grid_yaml(
      "image: a.pgm\nresolution: 0.5\norigin:\n  - -0.75\n  - -0.75\n  - 0.0\nwidth: 3\nheight: 3\n",
      err);
  ASSERT_TRUE(m) << err;
  EXPECT_DOUBLE_EQ(m->origin_y_m, -0.75);
  EXPECT_FALSE(tt::decode_grid_yaml("image: a.pgm\nwidth: 3\nheight: 3\n", err));
  EXPECT_NE(err.find("resolution"), std::string::npos);
}

TEST(TerrainGridFiles, ChecksumsMatchKnownValues) {
  const char* s = "123456789";
  const auto* b = reinterpret_cast<const std::uint8_t*>(s);
  EXPECT_EQ(tt::crc32(b, 9), 0xCBF43926U);    // CRC-32/ISO-HDLC check value
  EXPECT_EQ(tt::adler32(b, 9), 0x091E01DEU);  // Adler-32 check value
}

// Walks the PNG: signature, chunk CRCs, IHDR, stored deflate blocks, Adler-32; returns the
// decoded raw scanlines.
std::vector<std::uint8_t> decode_png(const std::vector<std::uint8_t>& png, int& w, int& h) {
  const std::uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  EXPECT_EQ(std::memcmp(png.data(), sig, 8), 0);
  std::size_t pos = 8;
  std::vector<std::uint8_t> idat;
  bool end = false;
  while (pos + 12 <= png.size() && !end) {
    const std::uint32_t len = be32(&png[pos]);
    const std::string type(reinterpret_cast<const char*>(&png[pos + 4]), 4);
    EXPECT_LE(pos + 12 + len, png.size());
    EXPECT_EQ(be32(&png[pos + 8 + len]), tt::crc32(&png[pos + 4], 4 + len)) << type;
    if (type == "IHDR") {
      w = static_cast<int>(be32(&png[pos + 8]));
      h = static_cast<int>(be32(&png[pos + 12]));
      EXPECT_EQ(png[pos + 16], 8);
      EXPECT_EQ(png[pos + 17], 2);
    } else if (type == "IDAT") {
      idat.insert(idat.end(), png.begin() + static_cast<long>(pos + 8),
                  png.begin() + static_cast<long>(pos + 8 + len));
    } else if (type == "IEND") {
      end = true;
    }
    pos += 12 + len;
  }
  EXPECT_TRUE(end);
  EXPECT_EQ(pos, png.size());
  EXPECT_EQ(((idat[0] << 8) | idat[1]) % 31, 0);  // zlib header check bits
  std::vector<std::uint8_t> raw;
  std::size_t p = 2;
  for (;;) {
    const std::uint8_t hdr = idat[p];
    EXPECT_EQ(hdr & 0x6, 0);  // stored block
    const unsigned len = static_cast<unsigned>(idat[p + 1]) | (static_cast<unsigned>(idat[p + 2]) << 8U);
    const unsigned nlen = static_cast<unsigned>(idat[p + 3]) | (static_cast<unsigned>(idat[p + 4]) << 8U);
    EXPECT_EQ(len ^ 0xFFFFU, nlen);
    raw.insert(raw.end(), idat.begin() + static_cast<long>(p + 5),
               idat.begin() + static_cast<long>(p + 5 + len));
    p += 5 + len;
    if ((hdr & 1) != 0) break;
  }
  EXPECT_EQ(be32(&idat[p]), tt::adler32(raw.data(), raw.size()));
  return raw;
}

TEST(TerrainGridFiles, PngDecodesToThesisColours) {
  const LabelGrid g = sample_grid();
  const int scale = 2;
  const auto rgb = tt::render_rgb(g, scale);
  const auto png = tt::encode_png_rgb(6, 6, rgb);
  int w = 0, h = 0;
  const auto raw = decode_png(png, w, h);
  ASSERT_EQ(w, 6);
  ASSERT_EQ(h, 6);
  ASSERT_EQ(raw.size(), 6U * (1 + 18));
  auto pixel = [&](int x, int y) {
    const std::uint8_t* q = &raw[static_cast<std::size_t>(y) * 19 + 1 + static_cast<std::size_t>(x) * 3];
    return std::array<std::uint8_t, 3>{q[0], q[1], q[2]};
  };
  EXPECT_EQ(raw[0], 0);  // filter type None
  EXPECT_EQ(pixel(0, 0), tt::label_rgb(Terrain::Obstacle));  // row 0 = largest y
  EXPECT_EQ(pixel(1, 5), tt::label_rgb(Terrain::Street));
  EXPECT_EQ(pixel(5, 5), tt::label_rgb(Terrain::Rough));
  EXPECT_EQ(pixel(3, 3), tt::label_rgb(Terrain::Unknown));
}

TEST(TerrainGridFiles, LargePngSpansSeveralStoredBlocks) {
  LabelGrid g(terraind::GridGeometry{0.51282, 195});
  g.at(10, 20) = Terrain::Obstacle;
  const auto rgb = tt::render_rgb(g, 2);
  const auto png = tt::encode_png_rgb(390, 390, rgb);
  int w = 0, h = 0;
  const auto raw = decode_png(png, w, h);
  EXPECT_EQ(raw.size(), 390U * (1 + 390 * 3));
  EXPECT_GT(raw.size(), 65535U * 3);
}

TEST(TerrainGridFiles, WriteAndReadBack) {
  const auto dir = std::filesystem::temp_directory_path() / "terraind_test_grid_files";
  std::filesystem::remove_all(dir);
  const LabelGrid g = sample_grid();
  terraind::files::write_grid_files(dir / "grids" / "000007", g);
  EXPECT_TRUE(std::filesystem::exists(dir / "grids" / "000007.png"));
  const LabelGrid back = terraind::files::read_grid_files(dir / "grids" / "000007");
  EXPECT_EQ(back.geometry.cells, 3);
  EXPECT_DOUBLE_EQ(back.geometry.cell_m, 0.5);
  EXPECT_EQ(back.labels, g.labels);
  EXPECT_THROW(terraind::files::read_grid_files(dir / "missing"), std::runtime_error);
  std::filesystem::remove_all(dir);
}

}  // namespace
