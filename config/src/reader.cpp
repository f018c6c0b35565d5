#include "reader.hpp"

#include <arpa/inet.h>
#include <yaml-cpp/eventhandler.h>
#include <netinet/in.h>

#include <cmath>
#include <limits>
#include <map>
#include <sstream>
#include <type_traits>

namespace terraind::config::detail {

namespace {
/// The base of a YAML integer as written: 16 with 0x (CAN ids), else 10; 0 (refused) for a
/// leading zero, which strtoll's base 0 would read as octal (port 02370 would be 1272).
int integer_base(const std::string& s) {
  const std::size_t i = (!s.empty() && (s[0] == '-' || s[0] == '+')) ? 1 : 0;
  if (s.size() > i + 2 && s[i] == '0' && (s[i + 1] == 'x' || s[i + 1] == 'X')) return 16;
  return (s.size() > i + 1 && s[i] == '0') ? 0 : 10;
}

/// `s` as a whole as T (long long or unsigned long long; no sign at all for the latter).
template <class T>
bool parse_integer(const std::string& s, T& out) {
  const int base = integer_base(s);
  if (base == 0 || (std::is_unsigned_v<T> && !s.empty() && (s[0] == '-' || s[0] == '+'))) return false;
  try {
    std::size_t used = 0;
    if constexpr (std::is_unsigned_v<T>) out = std::stoull(s, &used, base);
    else out = std::stoll(s, &used, base);
    return used == s.size();
  } catch (const std::exception&) {
    return false;
  }
}

bool is_ipv4(const std::string& host) {
  in_addr a{};
  return ::inet_pton(AF_INET, host.c_str(), &a) == 1;
}

/// What the integer getters accept, said when a value is not one.
constexpr const char* kIntegerSyntax = " (decimal, or hex with 0x; no leading zero)";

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
  // yaml-cpp keeps a key given twice and finds the first: the second would be dropped unseen.
  if (node_ && node_.IsMap()) {
    std::map<std::string, std::string> first_line;
    for (auto it = node_.begin(); it != node_.end(); ++it) {
      if (!it->first.IsScalar()) continue;
      const std::string k = it->first.Scalar();
      const std::string l = line_of(it->first);
      if (const auto [at, fresh] = first_line.emplace(k, l); !fresh) {
        std::ostringstream o;
        o << ctx_.origin;
        if (!l.empty()) o << ":" << l;
        o << ": key '" << full(k) << "' given twice";
        if (!at->second.empty()) o << " (first on line " << at->second << ")";
        throw ConfigError(o.str());
      }
    }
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
  const bool given = cn && cn.IsMap() && cn[key];
  const YAML::Node n = given ? cn[key] : YAML::Node();
  const std::string l = given ? line_of(n) : line_of(node_);
  if (given && l.empty()) {
    o << " (--set)";  // only an override's value has no place in the file
  } else if (!l.empty()) {
    o << ":" << l;
  }
  o << ": key '" << full(key) << "'";
  return o.str();
}

void MapReader::fail(const std::string& key, const std::string& what) const {
  throw ConfigError(where(key) + ": " + what);
}

YAML::Node MapReader::find_section(const std::string& key) {
  read_.insert(key);
  if (!node_ || !node_.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
  const YAML::Node& cn = node_;
  YAML::Node n = cn[key];
  // `status:` with its keys commented out is an empty section
  if (!n || n.IsNull()) return YAML::Node(YAML::NodeType::Undefined);
  return n;
}

YAML::Node MapReader::find(const std::string& key) {
  YAML::Node n = find_section(key);
  if (n.IsDefined()) return n;
  // `size_m:` or `size_m: ~` says nothing: refused, so that it is not taken for the default
  if (node_ && node_.IsMap()) {
    for (auto it = node_.begin(); it != node_.end(); ++it) {
      if (!it->first.IsScalar() || it->first.Scalar() != key || !it->second.IsNull()) continue;
      std::ostringstream o;
      o << ctx_.origin;  // the key's own line: a missing value has none of its own
      if (const auto l = line_of(it->first); !l.empty()) o << ":" << l;
      o << ": key '" << full(key) << "': has no value (leave the key out for its default)";
      throw ConfigError(o.str());
    }
  }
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
    if (n.Scalar().find_first_of("xX") != std::string::npos) throw std::invalid_argument("hex");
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
  if (!parse_integer(n.Scalar(), v)) {
    fail(key, "expected an integer, got '" + n.Scalar() + "'" + kIntegerSyntax);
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
  if (!parse_integer(n.Scalar(), v)) {
    fail(key, "expected a non-negative integer, got '" + n.Scalar() + "'" + kIntegerSyntax);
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
  unsigned long long v = 0;
  if (!parse_integer(n.Scalar(), v)) {
    fail(key, "expected a non-negative integer, got '" + n.Scalar() + "'" + kIntegerSyntax);
  }
  out = v;
  return true;
}

bool MapReader::get(const std::string& key, std::vector<int>& out, int lo, int hi) {
  YAML::Node n = find(key);
  if (!n.IsDefined()) return false;
  if (!n.IsSequence()) fail(key, "expected a list of integers");
  std::vector<int> v;
  for (const auto& e : n) {
    long long x = 0;
    if (!e.IsScalar() || !parse_integer(e.Scalar(), x)) {
      fail(key, "expected a list of integers, got '" + (e.IsScalar() ? e.Scalar() : "?") + "'" + kIntegerSyntax);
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

bool MapReader::get_endpoint(const std::string& key, std::string& out, bool allow_empty, bool allow_localhost) {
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
  if (std::stol(port) == 0) fail(key, "port of '" + v + "' is 0 (expected 1-65535)");
  // The status endpoint, the grid socket and the test ECU's socket bind or send to an address,
  // not a name: checked here rather than failing at start-up.
  const std::string host = v.substr(0, colon);
  if (!(allow_localhost && host == "localhost") && !is_ipv4(host)) {
    fail(key, "host of '" + v + "' is not an IPv4 address (e.g. 127.0.0.1)");
  }
  out = v;
  return true;
}

bool MapReader::get_ipv4(const std::string& key, std::string& out, bool allow_empty) {
  std::string v;
  if (!get(key, v)) return false;
  if (!(v.empty() && allow_empty) && !is_ipv4(v)) {
    fail(key, "'" + v + "' is not an IPv4 address (dotted quad, e.g. 192.168.1.201)");
  }
  out = v;
  return true;
}

MapReader MapReader::sub(const std::string& key) {
  YAML::Node n = find_section(key);
  if (n.IsDefined() && !n.IsMap()) fail(key, "expected a mapping");
  return MapReader(n.IsDefined() ? n : YAML::Node(YAML::NodeType::Undefined), full(key), ctx_);
}

std::vector<MapReader> MapReader::sub_list(const std::string& key) {
  YAML::Node n = find_section(key);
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

namespace {
/// Notes where each document starts; the events themselves are not needed.
struct DocumentMarks final : YAML::EventHandler {
  YAML::Mark last_start;
  void OnDocumentStart(const YAML::Mark& m) override { last_start = m; }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t, const std::string&) override {}
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
  void OnMapEnd() override {}
};
}  // namespace

YAML::Node load_document(const std::string& yaml, const std::string& origin) {
  // YAML::Load reads the first document. Whether there is a second is asked of the parser
  // once, not with YAML::LoadAll: on some malformed input (" ,") yaml-cpp 0.7's parser hands
  // out empty documents without end, and LoadAll would collect them until memory runs out.
  YAML::Node root;
  bool second = false;
  DocumentMarks marks;
  try {
    root = YAML::Load(yaml);
    std::istringstream in(yaml);
    YAML::Parser parser(in);
    (void)parser.HandleNextDocument(marks);
    second = parser.HandleNextDocument(marks);
  } catch (const YAML::ParserException& e) {
    std::ostringstream o;
    o << origin << ":" << (e.mark.line + 1) << ":" << (e.mark.column + 1) << ": YAML syntax error: " << e.msg;
    throw ConfigError(o.str());
  }
  if (second) {
    std::ostringstream o;
    o << origin;
    if (!marks.last_start.is_null() && marks.last_start.line >= 0) o << ":" << (marks.last_start.line + 1);
    o << ": a second YAML document (after --- or stray text): a file holds one";
    throw ConfigError(o.str());
  }
  return root;
}

void MapReader::require(bool ok, const std::string& key, const std::string& what) {
  if (ok || has_deferred_) return;
  has_deferred_ = true;
  deferred_key_ = key;
  deferred_what_ = what;
}

void MapReader::finish() const {
  if (!node_ || !node_.IsMap()) {
    if (has_deferred_) fail(deferred_key_, deferred_what_);
    return;
  }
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
  if (has_deferred_) fail(deferred_key_, deferred_what_);
}

}  // namespace terraind::config::detail
