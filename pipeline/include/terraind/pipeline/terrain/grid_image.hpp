// Pure encoders for the grid output files of DESIGN.md ("Grid output"): PGM (P5), the
// map_server-style YAML and a colour PNG. No I/O here: they fill byte buffers the caller owns;
// daemon/grid_files.hpp writes them to disk.
//
// Image layout (DESIGN.md): column index grows with x (forward), row 0 holds the largest y
// (left), so cell (ix, iy) of a grid with N cells per side is pixel (col = ix, row = N-1-iy).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "terraind/pipeline/terrain.hpp"

namespace terraind::terrain {

/// Overlay codes drawn over the labels in the colour picture (thesis colours).
enum class Overlay : std::uint8_t { None = 0, Track = 1, Prediction = 2 };

/// RGB of a label in the thesis' colours: Unknown black, Street grey, Rough brown,
/// Obstacle red.
std::array<std::uint8_t, 3> label_rgb(Terrain t);
/// RGB of an overlay: tracks blue, predictions yellow.
std::array<std::uint8_t, 3> overlay_rgb(Overlay o);

/// Binary PGM (P5, maxval 255), one byte per cell holding the label code 0-3.
std::vector<std::uint8_t> encode_pgm(const LabelGrid& grid);

/// Parsed P5 image (any maxval <= 255, '#' comments allowed in the header).
struct PgmImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> pixels;  ///< row-major, row 0 first
};
/// Parses a P5 PGM; on failure returns nullopt and sets `error`.
std::optional<PgmImage> decode_pgm(const std::uint8_t* data, std::size_t size, std::string& error);

/// The PREFIX.yaml text: image (file name of the PGM, relative to the YAML), resolution,
/// origin [x, y, 0.0] (outer corner of the cell at the image's last row, first column), width,
/// height, mode: raw, the map_server thresholds (unused in raw mode, but its reader wants
/// them) and the labels map.
std::string encode_grid_yaml(const LabelGrid& grid, std::string_view image_name);

/// Metadata read back from a PREFIX.yaml written by encode_grid_yaml (or by hand in the same
/// keys).
struct GridYaml {
  std::string image;
  double resolution_m = 0.0;
  double origin_x_m = 0.0;
  double origin_y_m = 0.0;
  int width = 0;
  int height = 0;
};
/// A small reader for the keys above (flow or block style origin); nullopt + `error` when a
/// key is missing or malformed.
std::optional<GridYaml> decode_grid_yaml(std::string_view text, std::string& error);

/// Label grid from a decoded PGM + YAML (square grids only, codes 0-3); nullopt + `error`.
std::optional<LabelGrid> grid_from_image(const PgmImage& pgm, const GridYaml& meta,
                                         std::string& error);

/// RGB picture (row-major, 3 bytes per pixel) of the grid, `scale` pixels per cell side.
/// `overlay` (optional, one code per cell, iy * cells + ix) paints tracks / predictions.
std::vector<std::uint8_t> render_rgb(const LabelGrid& grid, int scale,
                                     std::span<const Overlay> overlay = {});

/// CRC-32 (ISO-HDLC, as PNG chunks use) and Adler-32 (zlib stream trailer).
std::uint32_t crc32(const std::uint8_t* data, std::size_t size, std::uint32_t crc = 0);
std::uint32_t adler32(const std::uint8_t* data, std::size_t size, std::uint32_t adler = 1);

/// PNG (8-bit RGB, no interlace) of `rgb` (width * height * 3 bytes). The zlib stream uses
/// stored (uncompressed) deflate blocks, so no compression library is needed.
std::vector<std::uint8_t> encode_png_rgb(int width, int height, std::span<const std::uint8_t> rgb);

}  // namespace terraind::terrain
