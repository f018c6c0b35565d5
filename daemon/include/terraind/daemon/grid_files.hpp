// Grid and per-point output files (DESIGN.md "Per-point output" and "Grid output"), and the
// KITTI-layout scan / label files the offline commands read.
//
//   write_grid_files("out/grids/000012", grid) writes out/grids/000012.pgm, .yaml and .png;
//   read_grid_files("out/grids/000012") reads the .yaml and the .pgm it names back.
// These run off the real-time path (replay, classify, eval, render): they allocate and throw
// std::runtime_error naming the file on any failure.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "terraind/pipeline/point.hpp"
#include "terraind/pipeline/terrain.hpp"
#include "terraind/pipeline/terrain/grid_image.hpp"

namespace terraind::files {

/// Pixels per cell side of the PNG written beside every grid.
inline constexpr int kGridPngScale = 2;

/// Writes PREFIX.pgm, PREFIX.yaml (its `image:` is the PGM's file name, so the pair can be
/// moved together) and PREFIX.png (thesis colours, kGridPngScale pixels per cell; `overlay`
/// optional, one code per cell: tracks / predictions). Creates the parent folder.
void write_grid_files(const std::filesystem::path& prefix, const LabelGrid& grid,
                      std::span<const terrain::Overlay> overlay = {});

/// Reads PREFIX.yaml and the PGM it names (relative to the YAML) back into a grid.
LabelGrid read_grid_files(const std::filesystem::path& prefix);

/// Writes a colour PNG of the grid, `scale` pixels per cell side.
void write_grid_png(const std::filesystem::path& file, const LabelGrid& grid, int scale,
                    std::span<const terrain::Overlay> overlay = {});

/// Per-point labels: one byte per input point, same order (0 unknown .. 3 obstacle).
void write_point_labels(const std::filesystem::path& file, std::span<const std::uint8_t> labels);
std::vector<std::uint8_t> read_point_labels(const std::filesystem::path& file);

/// A KITTI-layout scan (float32 x, y, z, intensity per point, little-endian). The
/// intensity is kept as stored (KITTI remission 0-1, RELLIS-3D's Ouster values as they are).
std::vector<Point> read_kitti_scan(const std::filesystem::path& file);
/// SemanticKITTI labels: uint32 per point, class id in the low 16 bits (returned), instance
/// id in the high 16 bits (dropped).
std::vector<std::uint16_t> read_label_classes(const std::filesystem::path& file);

/// Whole file as bytes; throws naming the file.
std::vector<std::uint8_t> read_bytes(const std::filesystem::path& file);
/// Writes bytes (creating the parent folder); throws naming the file.
void write_bytes(const std::filesystem::path& file, std::span<const std::uint8_t> bytes);

}  // namespace terraind::files
