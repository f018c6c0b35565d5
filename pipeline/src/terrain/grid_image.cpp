#include "terraind/pipeline/terrain/grid_image.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace terraind::terrain {

namespace {

void put_be32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  out.push_back(static_cast<std::uint8_t>(v >> 24));
  out.push_back(static_cast<std::uint8_t>(v >> 16));
  out.push_back(static_cast<std::uint8_t>(v >> 8));
  out.push_back(static_cast<std::uint8_t>(v));
}

// One PNG chunk: length, type, data, CRC over type + data (PNG spec 5.3).
void put_chunk(std::vector<std::uint8_t>& out, const char type[4],
               const std::vector<std::uint8_t>& data) {
  put_be32(out, static_cast<std::uint32_t>(data.size()));
  const std::size_t type_at = out.size();
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(type[i]));
  out.insert(out.end(), data.begin(), data.end());
  put_be32(out, crc32(out.data() + type_at, 4 + data.size()));
}

std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t n = 0; n < 256; ++n) {
    std::uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c & 1U) != 0 ? 0xEDB88320U ^ (c >> 1) : c >> 1;
    t[n] = c;
  }
  return t;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

bool parse_double(std::string_view s, double& out) {
  s = trim(s);
  if (s.empty()) return false;
  // std::from_chars for double is available in GCC 12 (Debian 12).
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(out);
}

/// The shortest text that reads back as exactly `v` (0.51282 stays 0.51282): a reader of the
/// YAML gets the very resolution and origin the grid was built with.
std::string round_trip(double v) {
  char b[40];
  const auto r = std::to_chars(b, b + sizeof b, v);
  return std::string(b, r.ptr);
}

/// The image name as a YAML scalar: as it is when plain, double-quoted when it holds what YAML
/// would read otherwise (": ", " #", a leading [ or {, quotes, ...).
std::string yaml_scalar(std::string_view name) {
  bool plain = !name.empty();
  for (const char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                    c == '-' || c == '.' || c == '/' || c == '+';
    plain = plain && ok;
  }
  if (plain && name.front() != '-') return std::string(name);
  std::string q = "\"";
  for (const char c : name) {
    if (c == '"' || c == '\\') q += '\\';
    q += c;
  }
  return q + "\"";
}

bool parse_int(std::string_view s, int& out) {
  s = trim(s);
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

}  // namespace

std::array<std::uint8_t, 3> label_rgb(Terrain t) {
  switch (t) {
    case Terrain::Street: return {128, 128, 128};
    case Terrain::Rough: return {139, 90, 43};
    case Terrain::Obstacle: return {220, 20, 20};
    case Terrain::Unknown: break;
  }
  return {0, 0, 0};
}

std::array<std::uint8_t, 3> overlay_rgb(Overlay o) {
  switch (o) {
    case Overlay::Track: return {30, 80, 255};
    case Overlay::Prediction: return {255, 220, 0};
    case Overlay::None: break;
  }
  return {0, 0, 0};
}

std::vector<std::uint8_t> encode_pgm(const LabelGrid& grid) {
  const int n = grid.geometry.cells;
  char header[64];
  const int len = std::snprintf(header, sizeof header, "P5\n%d %d\n255\n", n, n);
  std::vector<std::uint8_t> out(header, header + len);
  out.reserve(out.size() + static_cast<std::size_t>(n) * static_cast<std::size_t>(n));
  for (int row = 0; row < n; ++row) {
    const int iy = n - 1 - row;  // row 0 holds the largest y
    for (int ix = 0; ix < n; ++ix) out.push_back(static_cast<std::uint8_t>(grid.at(ix, iy)));
  }
  return out;
}

std::optional<PgmImage> decode_pgm(const std::uint8_t* data, std::size_t size, std::string& error) {
  std::size_t pos = 0;
  std::array<long, 3> vals{};
  auto is_space = [](std::uint8_t c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; };
  if (size < 3 || data[0] != 'P' || data[1] != '5' || !is_space(data[2])) {
    error = "not a binary PGM (magic P5 and a space missing)";  // "P5117" is not P5 with 117
    return std::nullopt;
  }
  pos = 2;
  for (int k = 0; k < 3; ++k) {
    for (;;) {
      while (pos < size && is_space(data[pos])) ++pos;
      if (pos < size && data[pos] == '#') {
        while (pos < size && data[pos] != '\n') ++pos;
        continue;
      }
      break;
    }
    long v = 0;
    int digits = 0;
    while (pos < size && data[pos] >= '0' && data[pos] <= '9' && digits < 9) {
      v = v * 10 + (data[pos] - '0');
      ++pos;
      ++digits;
    }
    if (digits == 0) {
      error = "malformed PGM header";
      return std::nullopt;
    }
    vals[static_cast<std::size_t>(k)] = v;
  }
  if (pos >= size || !is_space(data[pos])) {
    error = "malformed PGM header (no whitespace after maxval)";
    return std::nullopt;
  }
  ++pos;  // exactly one whitespace byte before the raster
  if (vals[0] <= 0 || vals[1] <= 0 || vals[0] > 100000 || vals[1] > 100000) {
    error = "PGM size out of range";
    return std::nullopt;
  }
  if (vals[2] <= 0 || vals[2] > 255) {
    error = "PGM maxval must be 1..255 (one byte per pixel)";
    return std::nullopt;
  }
  const auto need = static_cast<std::size_t>(vals[0]) * static_cast<std::size_t>(vals[1]);
  if (size - pos < need) {
    error = "PGM raster truncated: " + std::to_string(size - pos) + " of " +
            std::to_string(need) + " bytes";
    return std::nullopt;
  }
  PgmImage img;
  img.width = static_cast<int>(vals[0]);
  img.height = static_cast<int>(vals[1]);
  img.pixels.assign(data + pos, data + pos + need);
  return img;
}

std::string encode_grid_yaml(const LabelGrid& grid, std::string_view image_name) {
  const auto& g = grid.geometry;
  char buf[512];
  // origin: the outer corner of the cell at the image's last row (iy = 0, smallest y) and
  // first column (ix = 0, smallest x): the grid's minimum corner in the sensor frame.
  const std::string res = round_trip(g.cell_m), org = round_trip(g.origin_m());
  std::snprintf(buf, sizeof buf,
                "resolution: %s\norigin: [%s, %s, 0.0]\nwidth: %d\nheight: %d\n"
                "mode: raw\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
                "labels: {0: unknown, 1: street, 2: rough, 3: obstacle}\n",
                res.c_str(), org.c_str(), org.c_str(), g.cells, g.cells);
  return "image: " + yaml_scalar(image_name) + "\n" + buf;
}

std::optional<GridYaml> decode_grid_yaml(std::string_view text, std::string& error) {
  GridYaml m;
  bool have_res = false, have_org = false, have_w = false, have_h = false, have_img = false;
  std::size_t pos = 0;
  std::vector<std::string_view> lines;
  while (pos <= text.size()) {
    const auto nl = text.find('\n', pos);
    const auto end = nl == std::string_view::npos ? text.size() : nl;
    lines.push_back(text.substr(pos, end - pos));
    if (nl == std::string_view::npos) break;
    pos = nl + 1;
  }
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string_view line = lines[i];
    if (line.empty() || line[0] == ' ' || line[0] == '#' || line[0] == '-') continue;
    const auto colon = line.find(':');
    if (colon == std::string_view::npos) continue;
    const std::string_view key = trim(line.substr(0, colon));
    const std::string_view val = trim(line.substr(colon + 1));
    if (key == "image") {
      if (val.size() >= 2 && val.front() == '"' && val.back() == '"') {
        m.image.clear();
        for (std::size_t k = 1; k + 1 < val.size(); ++k) {
          if (val[k] == '\\' && k + 2 < val.size()) ++k;
          m.image += val[k];
        }
      } else {
        m.image = std::string(val);
      }
      have_img = !m.image.empty();
    } else if (key == "resolution") {
      have_res = parse_double(val, m.resolution_m) && m.resolution_m > 0.0;
    } else if (key == "width") {
      have_w = parse_int(val, m.width);
    } else if (key == "height") {
      have_h = parse_int(val, m.height);
    } else if (key == "origin") {
      std::vector<std::string_view> parts;
      if (!val.empty() && val.front() == '[') {
        const auto close = val.find(']');
        if (close == std::string_view::npos) break;
        std::string_view inner = val.substr(1, close - 1);
        while (!inner.empty()) {
          const auto comma = inner.find(',');
          parts.push_back(inner.substr(0, comma));
          if (comma == std::string_view::npos) break;
          inner.remove_prefix(comma + 1);
        }
      } else {  // block style: "- x" lines
        for (std::size_t j = i + 1; j < lines.size(); ++j) {
          const std::string_view l = trim(lines[j]);
          if (l.empty() || l.front() != '-') break;
          parts.push_back(l.substr(1));
        }
      }
      // [x, y, yaw]: a grid in the sensor's own axes has no yaw; a rotated map is not one
      double yaw = 0.0;
      have_org = parts.size() >= 2 && parse_double(parts[0], m.origin_x_m) &&
                 parse_double(parts[1], m.origin_y_m) &&
                 (parts.size() < 3 || (parse_double(parts[2], yaw) && yaw == 0.0));
    }
  }
  const char* missing = !have_img ? "image" : !have_res ? "resolution" : !have_org ? "origin"
                      : !have_w ? "width" : !have_h ? "height" : nullptr;
  if (missing != nullptr) {
    error = std::string("grid YAML: key '") + missing + "' missing or malformed";
    return std::nullopt;
  }
  return m;
}

std::optional<LabelGrid> grid_from_image(const PgmImage& pgm, const GridYaml& meta,
                                         std::string& error) {
  if (pgm.width != meta.width || pgm.height != meta.height) {
    error = "PGM is " + std::to_string(pgm.width) + "x" + std::to_string(pgm.height) +
            " but the YAML says " + std::to_string(meta.width) + "x" + std::to_string(meta.height);
    return std::nullopt;
  }
  if (pgm.width != pgm.height) {
    error = "grid is not square";
    return std::nullopt;
  }
  GridGeometry g;
  g.cell_m = meta.resolution_m;
  g.cells = pgm.width;
  if (!(std::abs(g.origin_m() - meta.origin_x_m) <= 1e-3 * g.cell_m) ||
      !(std::abs(g.origin_m() - meta.origin_y_m) <= 1e-3 * g.cell_m)) {
    error = "grid origin is not centred on the sensor";
    return std::nullopt;
  }
  LabelGrid grid(g);
  const int n = g.cells;
  for (int row = 0; row < n; ++row) {
    for (int ix = 0; ix < n; ++ix) {
      const std::uint8_t v = pgm.pixels[static_cast<std::size_t>(row * n + ix)];
      if (v >= kNumTerrain) {
        error = "PGM value " + std::to_string(v) + " is not a label code (0-3)";
        return std::nullopt;
      }
      grid.at(ix, n - 1 - row) = static_cast<Terrain>(v);
    }
  }
  return grid;
}

std::vector<std::uint8_t> render_rgb(const LabelGrid& grid, int scale,
                                     std::span<const Overlay> overlay) {
  const int n = grid.geometry.cells;
  const int s = scale < 1 ? 1 : scale;
  const int w = n * s;
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w) * static_cast<std::size_t>(w) * 3U);
  const bool with_overlay = overlay.size() == grid.labels.size();
  for (int row = 0; row < n; ++row) {
    const int iy = n - 1 - row;
    for (int ix = 0; ix < n; ++ix) {
      const auto cell = static_cast<std::size_t>(iy * n + ix);
      std::array<std::uint8_t, 3> c = label_rgb(grid.labels[cell]);
      if (with_overlay && overlay[cell] != Overlay::None) c = overlay_rgb(overlay[cell]);
      for (int dy = 0; dy < s; ++dy) {
        auto* px = rgb.data() + (static_cast<std::size_t>(row * s + dy) * static_cast<std::size_t>(w) +
                                 static_cast<std::size_t>(ix * s)) * 3U;
        for (int dx = 0; dx < s; ++dx) {
          px[3 * dx] = c[0];
          px[3 * dx + 1] = c[1];
          px[3 * dx + 2] = c[2];
        }
      }
    }
  }
  return rgb;
}

std::uint32_t crc32(const std::uint8_t* data, std::size_t size, std::uint32_t crc) {
  static const std::array<std::uint32_t, 256> table = make_crc_table();
  std::uint32_t c = crc ^ 0xFFFFFFFFU;
  for (std::size_t i = 0; i < size; ++i) c = table[(c ^ data[i]) & 0xFFU] ^ (c >> 8);
  return c ^ 0xFFFFFFFFU;
}

std::uint32_t adler32(const std::uint8_t* data, std::size_t size, std::uint32_t adler) {
  constexpr std::uint32_t kMod = 65521;
  std::uint32_t a = adler & 0xFFFFU;
  std::uint32_t b = adler >> 16;
  for (std::size_t i = 0; i < size; ++i) {
    a = (a + data[i]) % kMod;
    b = (b + a) % kMod;
  }
  return (b << 16) | a;
}

std::vector<std::uint8_t> encode_png_rgb(int width, int height,
                                         std::span<const std::uint8_t> rgb) {
  const auto w = static_cast<std::size_t>(width);
  const auto h = static_cast<std::size_t>(height);
  // Raw scanlines: filter byte 0 (None) + the row's RGB bytes (PNG spec 7.2, 9.2).
  std::vector<std::uint8_t> raw;
  raw.reserve(h * (1 + 3 * w));
  for (std::size_t y = 0; y < h; ++y) {
    raw.push_back(0);
    const auto* row = rgb.data() + y * 3 * w;
    raw.insert(raw.end(), row, row + 3 * w);
  }
  // zlib stream (RFC 1950): CMF 0x78 (deflate, 32 K window), FLG 0x01 (check bits: 0x7801 is
  // a multiple of 31), stored deflate blocks (RFC 1951 3.2.4) of at most 65535 bytes, each
  // "BFINAL, BTYPE=00" + LEN + NLEN, then the Adler-32 of the raw data, big-endian.
  std::vector<std::uint8_t> z;
  z.reserve(raw.size() + raw.size() / 65535 * 5 + 16);
  z.push_back(0x78);
  z.push_back(0x01);
  std::size_t off = 0;
  do {
    const std::size_t len = std::min<std::size_t>(65535, raw.size() - off);
    const bool final_block = off + len == raw.size();
    z.push_back(final_block ? 1 : 0);
    const auto l16 = static_cast<std::uint16_t>(len);
    const auto nl16 = static_cast<std::uint16_t>(~l16);
    z.push_back(static_cast<std::uint8_t>(l16 & 0xFFU));
    z.push_back(static_cast<std::uint8_t>(l16 >> 8));
    z.push_back(static_cast<std::uint8_t>(nl16 & 0xFFU));
    z.push_back(static_cast<std::uint8_t>(nl16 >> 8));
    z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(off),
             raw.begin() + static_cast<std::ptrdiff_t>(off + len));
    off += len;
  } while (off < raw.size());
  put_be32(z, adler32(raw.data(), raw.size()));

  std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  std::vector<std::uint8_t> ihdr;
  put_be32(ihdr, static_cast<std::uint32_t>(width));
  put_be32(ihdr, static_cast<std::uint32_t>(height));
  ihdr.push_back(8);  // bit depth
  ihdr.push_back(2);  // colour type: truecolour (RGB)
  ihdr.push_back(0);  // compression: deflate
  ihdr.push_back(0);  // filter method 0
  ihdr.push_back(0);  // no interlace
  put_chunk(png, "IHDR", ihdr);
  put_chunk(png, "IDAT", z);
  put_chunk(png, "IEND", {});
  return png;
}

}  // namespace terraind::terrain
