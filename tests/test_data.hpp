// Where tests find the real data (../shared/data beside the repository) and the binary.
#pragma once

#include <filesystem>
#include <string>

namespace terraind::test {

inline std::filesystem::path data_dir() { return TERRAIND_DATA_DIR; }
inline std::filesystem::path data(const std::string& rel) { return data_dir() / rel; }
inline std::filesystem::path source_dir() { return TERRAIND_SOURCE_DIR; }

}  // namespace terraind::test
