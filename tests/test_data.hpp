// Where tests find the real data (../shared/data beside the repository) and the binary.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

namespace terraind::test {

inline std::filesystem::path data_dir() { return TERRAIND_DATA_DIR; }
inline std::filesystem::path data(const std::string& rel) { return data_dir() / rel; }
inline std::filesystem::path source_dir() { return TERRAIND_SOURCE_DIR; }

/// A whole file's bytes; throws naming the file when it cannot be read.
inline std::vector<std::uint8_t> read_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + p.string());
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace terraind::test
