// Internal: a validating reader over one YAML mapping. Every key read is remembered, so
// finish() can report the keys nobody asked for as unknown. Messages name the file, the
// line and the dotted key path.
#pragma once

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <initializer_list>
#include <set>
#include <string>
#include <vector>

#include "terraind/config/config.hpp"

namespace terraind::config::detail {

struct Context {
  std::string origin;                ///< file name for messages
  std::filesystem::path base_dir;    ///< relative paths resolve against this
};

class MapReader {
 public:
  MapReader(YAML::Node node, std::string prefix, const Context& ctx);

  bool get(const std::string& key, bool& out);
  bool get(const std::string& key, std::string& out);
  bool get(const std::string& key, double& out, double lo, double hi);
  bool get(const std::string& key, int& out, int lo, int hi);
  bool get(const std::string& key, std::uint16_t& out);
  bool get(const std::string& key, std::uint32_t& out, std::uint32_t lo, std::uint32_t hi);
  bool get(const std::string& key, std::uint64_t& out);
  bool get(const std::string& key, std::vector<int>& out, int lo, int hi);
  bool get(const std::string& key, std::vector<double>& out, double lo, double hi);
  bool get(const std::string& key, std::vector<std::string>& out);
  bool get_enum(const std::string& key, std::string& out,
                std::initializer_list<const char*> allowed);
  /// A path; relative paths resolve against the configuration file's directory.
  bool get_path(const std::string& key, std::filesystem::path& out);
  /// host:port with an IPv4 host ("localhost" too where `allow_localhost`) and port 1-65535.
  /// Empty string allowed when `allow_empty`.
  bool get_endpoint(const std::string& key, std::string& out, bool allow_empty, bool allow_localhost = false);
  /// A dotted-quad IPv4 address (empty allowed when `allow_empty`).
  bool get_ipv4(const std::string& key, std::string& out, bool allow_empty);

  /// A nested mapping (an absent key gives an empty reader).
  MapReader sub(const std::string& key);
  /// A list of mappings, one reader each (named key[0], key[1], ...); absent: empty.
  std::vector<MapReader> sub_list(const std::string& key);
  /// Throws ConfigError for every key that was not read (the first one found).
  /// Unknown keys first (a misspelt key must be named as such, not blamed on the default it
  /// left), then the first failed require().
  void finish() const;
  /// A check across keys of this mapping (`ok` false: `what` is wrong with `key`), reported by
  /// finish() after the unknown keys.
  void require(bool ok, const std::string& key, const std::string& what);

  [[noreturn]] void fail(const std::string& key, const std::string& what) const;
  [[nodiscard]] std::string where(const std::string& key) const;

 private:
  /// The value of `key`, Undefined when absent; a key given without a value fails.
  YAML::Node find(const std::string& key);
  /// The same for a section: one given without keys is taken as empty (absent).
  YAML::Node find_section(const std::string& key);
  std::string full(const std::string& key) const;
  YAML::Node node_;
  std::string prefix_;
  const Context& ctx_;
  std::set<std::string> read_;
  bool has_deferred_ = false;
  std::string deferred_key_, deferred_what_;
};

// Section parsers, one per area (config/src/section_*.cpp).
void parse_lidar(MapReader& root, Config& c);
void parse_terrain(MapReader& root, Config& c);
void parse_vehicle(MapReader& root, Config& c);
void parse_daemon(MapReader& root, Config& c);
void parse_egomotion(MapReader& root, Config& c);
void parse_tracking(MapReader& root, Config& c);  // after parse_egomotion
/// lidar.self_filter (section_terrain.cpp: the terrain grid applies it).
void parse_self_filter(MapReader& lidar, SelfFilterConfig& out);
/// Cross-section checks after everything is read (e.g. deadline vs. scan period).
void validate(const Context& ctx, const Config& c);

/// Parses `yaml` (a configuration, model or label map) as one YAML document: a syntax error
/// names its line and column, and a second document (after `---`), which YAML::Load would
/// drop unseen, is refused naming its line. Empty text gives a null node.
YAML::Node load_document(const std::string& yaml, const std::string& origin);

}  // namespace terraind::config::detail
