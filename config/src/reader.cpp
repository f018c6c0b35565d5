#include "reader.hpp"

#include <cmath>
#include <limits>
#include <sstream>

namespace terraind::config::detail {

namespace {
std::string line_of(const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  if (m.is_null() || m.line < 0) return "";
  return std::to_string(m.line + 1);
}
}  // namespace

MapReader::MapReader(YAML::Node node, std::string prefix, const Context& ctx)
    : node_(std::move(node)), prefix_(std::move(prefix)), ctx_(ctx) {
  if (node_ && !node_.IsNull() && !node_.IsMap()) {
    std::ostringstream o;
    o << ctx_.origin;
    if (auto l = line_of(node_); !l.empty()) o << ":" << l;
    o << ": key '" << (prefix_.empty() ? "<root>" : prefix_) << "': expected a mapping";
    throw ConfigError(o.str());
  }
}

std::string MapReader::full(const std::string& key) const {
  return prefix_.empty() ? key : prefix_ + "." + key;
}

std::string MapReader::where(const std::string& key) const {
  std::ostringstream o;
  o << ctx_.origin;
  const YAML::Node& cn = node_;
  // Constructed, not assigned: assigning the invalid node yaml-cpp returns for an absent key
  // throws InvalidNode, and fail() is also called for keys that are absent.
  const YAML::Node n = (cn && cn.IsMap()) ? cn[key] : YAML::Node();
  std::string l = n ? line_of(n) : line_of(node_);
  if (n && l.empty()) {
    o << " (--set)";
  } else if (!l.empty()) {
    o << ":" << l;
  }
  o << ": key '" << full(key) << "'";
  return o.str();
}

void MapReader::fail(const std::string& key, const std::string& what) const {
  throw ConfigError(where(key) + ": " + what);
}

YAML::Node MapReader::find(const std::string& key) {
  read_.insert(key);
  if (!node_ || !node_.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
  const YAML::Node& cn = node_;
  YAML::Node n = cn[key];
  if (!n || n.IsNull()) return YAML::Node(YAML::NodeType::Undefined);
  return n;
}

bool MapReader::get(const std::string& key, bool& out) {
  YAML::Node n = find(key);
  if (!n.IsDefined()) return false;
  if (!n.IsScalar()) fail(key, "expected true or false");
  const std::string s = n.Scalar();
  if (s == "true" || s == "yes" || s == "on") out = true;
  else if (s == "false" || s == "no" || s == "off") out = false;
  else fail(key, "expected true or false, got '" + s + "'");
  return true;
}

bool MapReader::get(const std::string& key, std::string& out) {
  YAML::Node n = find(key);
  if (!n.IsDefined()) return false;
  if (!n.IsScalar()) fail(key, "expected a string");
  out = n.Scalar();
  return true;
}

bool MapReader::get(const std::string& key, double& out, double lo, double hi) {
  YAML::Node n = find(key);
  if (!n.IsDefined()) return false;
  if (!n.IsScalar()) fail(key, "expected a number");
  double v = 0.0;
  try {
    std::size_t used = 0;
    v = std::stod(n.Scalar(), &used);
    if (used != n.Scalar().size()) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    fail(key, "expected a number, got '" + n.Scalar() + "'");
  }
  if (!std::isfinite(v) || v < lo || v > hi) {
    std::ostringstream o;
    o << "value " << n.Scalar() << " out of range [" << lo << ", " << hi << "]";
    fail(key, o.str());
  }
  out = v;
  return true;
}

bool MapReader::get(const std::string& key, int& out, int lo, int hi) {
  YAML::Node n = find(key);
  if (!n.IsDefined()) return false;
  if (!n.IsScalar()) fail(key, "expected an integer");
  long long v = 0;
  try {
    std::size_t used = 0;
    v = std::stoll(n.Scalar(), &used, 0);
    if (used != n.Scalar().size()) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    fail(key, "expected an integer, got '" + n.Scalar() + "'");
  }
  if (v < lo || v > hi) {
    fail(key, "value " + n.Scalar() + " out of range [" + std::to_string(lo) + ", " +
                  std::to_string(hi) + "]");
  }
  out = static_cast<int>(v);
  return true;
}

bool MapReader::get(const std::string& key, std::uint16_t& out) {
  int v = out;
  if (!get(key, v, 0, 65535)) return false;
  out = static_cast<std::uint16_t>(v);
  return true;
}

bool MapReader::get(const std::string& key, std::uint32_t& out, std::uint32_t lo,
                    std::uint32_t hi) {
  YAML::Node n = find(key);
  if (!n.IsDefined()) return false;
  if (!n.IsScalar()) fail(key, "expected an integer");
  unsigned long long v = 0;
  try {
    std::size_t used = 0;
    if (!n.Scalar().empty() && n.Scalar()[0] == '-') throw std::invalid_argument("neg");
    v = std::stoull(n.Scalar(), &used, 0);
    if (used != n.Scalar().size()) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    fail(key, "expected a non-negative integer, got '" + n.Scalar() + "'");
  }
  if (v < lo || v > hi) {
    fail(key, "value " + n.Scalar() + " out of range [" + std::to_string(lo) + ", " +
                  std::to_string(hi) + "]");
  }
  out = static_cast<std::uint32_t>(v);
  return true;
}

bool MapReader::get(const std::string& key, std::uint64_t& out) {
  YAML::Node n = find(key);
  if (!n.IsDefined()) return false;
  if (!n.IsScalar()) fail(key, "expected an integer");
  try {
    std::size_t used = 0;
    if (!n.Scalar().empty() && n.Scalar()[0] == '-') throw std::invalid_argument("neg");
    out = std::stoull(n.Scalar(), &used, 0);
    if (used != n.Scalar().size()) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    fail(key, "expected a non-negative integer, got '" + n.Scalar() + "'");
  }
  return true;
}

bool MapReader::get(const std::string& key, std::vector<int>& out, int lo, int hi) {
  YAML::Node n = find(key);
  if (!n.IsDefined()) return false;
  if (!n.IsSequence()) fail(key, "expected a list of integers");
  std::vector<int> v;
  for (const auto& e : n) {
    long long x = 0;
    try {
      std::size_t used = 0;
      x = std::stoll(e.Scalar(), &used, 0);
      if (used != e.Scalar().size()) throw std::invalid_argument("trailing");
    } catch (const std::exception&) {
      fail(key, "expected a list of integers, got '" + e.Scalar() + "'");
    }
    if (x < lo || x > hi) fail(key, "list value " + e.Scalar() + " out of range");
    v.push_back(static_cast<int>(x));
  }
  out = std::move(v);
  return true;
}

bool MapReader::get(const std::string& key, std::vector<double>& out, double lo, double hi) {
  YAML::Node n = find(key);
  if (!n.IsDefined()) return false;
  if (!n.IsSequence()) fail(key, "expected a list of numbers");
  std::vector<double> v;
  for (const auto& e : n) {
    double x = 0.0;
    try {
      if (!e.IsScalar()) throw std::invalid_argument("not scalar");
      std::size_t used = 0;
      x = std::stod(e.Scalar(), &used);
      if (used != e.Scalar().size()) throw std::invalid_argument("trailing");
    } catch (const std::exception&) {
      fail(key, "expected a list of numbers, got '" + (e.IsScalar() ? e.Scalar() : "?") + "'");
    }
    if (!std::isfinite(x) || x < lo || x > hi) fail(key, "list value " + e.Scalar() + " out of range");
    v.push_back(x);
  }
  out = std::move(v);
  return true;
}

bool MapReader::get(const std::string& key, std::vector<std::string>& out) {
  YAML::Node n = find(key);
  if (!n.IsDefined()) return false;
  if (!n.IsSequence()) fail(key, "expected a list of strings");
  std::vector<std::string> v;
  for (const auto& e : n) {
    if (!e.IsScalar()) fail(key, "expected a list of strings");
    v.push_back(e.Scalar());
  }
  out = std::move(v);
  return true;
}

bool MapReader::get_enum(const std::string& key, std::string& out,
                         std::initializer_list<const char*> allowed) {
  std::string v;
  if (!get(key, v)) return false;
  std::string list;
  for (const char* a : allowed) {
    if (v == a) {
      out = v;
      return true;
    }
    list += list.empty() ? a : std::string(", ") + a;
  }
  fail(key, "unknown value '" + v + "' (expected one of: " + list + ")");
}

bool MapReader::get_path(const std::string& key, std::filesystem::path& out) {
  std::string v;
  if (!get(key, v)) return false;
  if (v.empty()) {
    out.clear();
    return true;
  }
  std::filesystem::path p(v);
  out = p.is_absolute() ? p : (ctx_.base_dir / p).lexically_normal();
  return true;
}

bool MapReader::get_endpoint(const std::string& key, std::string& out, bool allow_empty) {
  std::string v;
  if (!get(key, v)) return false;
  if (v.empty()) {
    if (!allow_empty) fail(key, "must not be empty (expected host:port)");
    out.clear();
    return true;
  }
  const auto colon = v.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == v.size()) {
    fail(key, "expected host:port, got '" + v + "'");
  }
  const std::string port = v.substr(colon + 1);
  for (char ch : port) {
    if (ch < '0' || ch > '9') fail(key, "port of '" + v + "' is not a number");
  }
  if (port.size() > 5 || std::stol(port) > 65535) fail(key, "port of '" + v + "' above 65535");
  out = v;
  return true;
}

MapReader MapReader::sub(const std::string& key) {
  YAML::Node n = find(key);
  if (n.IsDefined() && !n.IsMap()) fail(key, "expected a mapping");
  return MapReader(n.IsDefined() ? n : YAML::Node(YAML::NodeType::Undefined), full(key), ctx_);
}

std::vector<MapReader> MapReader::sub_list(const std::string& key) {
  YAML::Node n = find(key);
  std::vector<MapReader> out;
  if (!n.IsDefined()) return out;
  if (!n.IsSequence()) fail(key, "expected a list of mappings");
  for (std::size_t i = 0; i < n.size(); ++i) {
    const std::string name = key + "[" + std::to_string(i) + "]";
    if (!n[i].IsMap()) fail(name, "expected a mapping");
    out.emplace_back(n[i], full(name), ctx_);
  }
  return out;
}

void MapReader::finish() const {
  if (!node_ || !node_.IsMap()) return;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    const std::string k = it->first.Scalar();
    if (read_.count(k) == 0) {
      std::ostringstream o;
      o << ctx_.origin;
      if (auto l = line_of(it->first); !l.empty()) o << ":" << l;
      else o << " (--set)";
      o << ": unknown key '" << full(k) << "'";
      throw ConfigError(o.str());
    }
  }
}

}  // namespace terraind::config::detail
