#include "terraind/daemon/grid_files.hpp"

#include <cstring>
#include <fstream>
#include <stdexcept>

namespace terraind::files {

namespace fs = std::filesystem;

namespace {

fs::path with_suffix(const fs::path& prefix, const char* ext) {
  return fs::path(prefix.string() + ext);
}

float le_float(const std::uint8_t* p) {
  const std::uint32_t u = static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
                          (static_cast<std::uint32_t>(p[2]) << 16) |
                          (static_cast<std::uint32_t>(p[3]) << 24);
  float f = 0.0F;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

}  // namespace

std::vector<std::uint8_t> read_bytes(const fs::path& file) {
  std::error_code ec;
  if (fs::exists(file, ec) && !fs::is_regular_file(file, ec)) {
    throw std::runtime_error(file.string() + ": not a regular file");  // a folder's "size" is not its bytes
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot open");
  in.seekg(0, std::ios::end);
  const auto size = in.tellg();
  if (size < 0) throw std::runtime_error(file.string() + ": cannot read");
  in.seekg(0, std::ios::beg);
  std::vector<std::uint8_t> data(static_cast<std::size_t>(size));
  if (!data.empty() && !in.read(reinterpret_cast<char*>(data.data()), size)) {
    throw std::runtime_error(file.string() + ": read failed");
  }
  return data;
}

void write_bytes(const fs::path& file, std::span<const std::uint8_t> bytes) {
  if (file.has_parent_path()) {
    std::error_code ec;
    fs::create_directories(file.parent_path(), ec);
  }
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error(file.string() + ": cannot create");
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error(file.string() + ": write failed");
}

void write_grid_files(const fs::path& prefix, const LabelGrid& grid,
                      std::span<const terrain::Overlay> overlay) {
  const fs::path pgm = with_suffix(prefix, ".pgm");
  write_bytes(pgm, terrain::encode_pgm(grid));
  const std::string yaml = terrain::encode_grid_yaml(grid, pgm.filename().string());
  write_bytes(with_suffix(prefix, ".yaml"),
              std::span(reinterpret_cast<const std::uint8_t*>(yaml.data()), yaml.size()));
  write_grid_png(with_suffix(prefix, ".png"), grid, kGridPngScale, overlay);
}

void write_grid_png(const fs::path& file, const LabelGrid& grid, int scale,
                    std::span<const terrain::Overlay> overlay) {
  const auto rgb = terrain::render_rgb(grid, scale, overlay);
  const int side = grid.geometry.cells * (scale < 1 ? 1 : scale);
  write_bytes(file, terrain::encode_png_rgb(side, side, rgb));
}

LabelGrid read_grid_files(const fs::path& prefix) {
  const fs::path yaml_file = with_suffix(prefix, ".yaml");
  const auto ybytes = read_bytes(yaml_file);
  std::string error;
  const auto meta = terrain::decode_grid_yaml(
      std::string_view(reinterpret_cast<const char*>(ybytes.data()), ybytes.size()), error);
  if (!meta) throw std::runtime_error(yaml_file.string() + ": " + error);
  fs::path image(meta->image);
  if (image.is_relative()) image = yaml_file.parent_path() / image;
  const auto pbytes = read_bytes(image);
  const auto pgm = terrain::decode_pgm(pbytes.data(), pbytes.size(), error);
  if (!pgm) throw std::runtime_error(image.string() + ": " + error);
  auto grid = terrain::grid_from_image(*pgm, *meta, error);
  if (!grid) throw std::runtime_error(yaml_file.string() + ": " + error);
  return std::move(*grid);
}

void write_point_labels(const fs::path& file, std::span<const std::uint8_t> labels) {
  write_bytes(file, labels);
}

std::vector<std::uint8_t> read_point_labels(const fs::path& file) { return read_bytes(file); }

std::vector<Point> read_kitti_scan(const fs::path& file) {
  const auto data = read_bytes(file);
  if (data.size() % 16 != 0) {
    throw std::runtime_error(file.string() + ": size " + std::to_string(data.size()) +
                             " is not a multiple of 16 bytes (float32 x, y, z, intensity)");
  }
  std::vector<Point> pts(data.size() / 16);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const std::uint8_t* p = data.data() + 16 * i;
    pts[i].x_m = le_float(p);
    pts[i].y_m = le_float(p + 4);
    pts[i].z_m = le_float(p + 8);
    pts[i].intensity = le_float(p + 12);
  }
  return pts;
}

std::vector<std::uint16_t> read_label_classes(const fs::path& file) {
  const auto data = read_bytes(file);
  if (data.size() % 4 != 0) {
    throw std::runtime_error(file.string() + ": size " + std::to_string(data.size()) +
                             " is not a multiple of 4 bytes (uint32 per point)");
  }
  std::vector<std::uint16_t> cls(data.size() / 4);
  for (std::size_t i = 0; i < cls.size(); ++i) {
    cls[i] = static_cast<std::uint16_t>(data[4 * i] | (data[4 * i + 1] << 8));
  }
  return cls;
}

}  // namespace terraind::files
