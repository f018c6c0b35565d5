#include <fstream>
#include <sstream>

#include "reader.hpp"

namespace terraind::config {

namespace {

using detail::Context;
using detail::MapReader;

std::vector<std::string> split_dots(const std::string& s) {
  std::vector<std::string> parts;
  std::string cur;
  for (char ch : s) {
    if (ch == '.') {
      parts.push_back(cur);
      cur.clear();
    } else {
      cur += ch;
    }
  }
  parts.push_back(cur);
  return parts;
}

// A copy of `n` without source marks, so that messages about an overridden key say "(--set)"
// instead of pointing at line 1 of the file (the mark of the --set text itself).
YAML::Node without_marks(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Scalar: {
      YAML::Node s(n.Scalar());
      s.SetTag(n.Tag());
      return s;
    }
    case YAML::NodeType::Sequence: {
      YAML::Node s(YAML::NodeType::Sequence);
      for (const auto& e : n) s.push_back(without_marks(e));
      return s;
    }
    case YAML::NodeType::Map: {
      YAML::Node m(YAML::NodeType::Map);
      for (const auto& kv : n) m[kv.first.Scalar()] = without_marks(kv.second);
      return m;
    }
    default:
      return YAML::Node(std::string());
  }
}

// Applies one `key.path=value` override to the document. Overrides of keys that the schema
// does not know are reported by the schema walk as unknown keys, like keys in the file.
void apply_override(YAML::Node& root, const std::string& ov) {
  const auto eq = ov.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError("--set '" + ov + "': expected key.path=value");
  }
  const std::string key = ov.substr(0, eq);
  const std::string value = ov.substr(eq + 1);
  const auto parts = split_dots(key);
  for (const auto& p : parts) {
    if (p.empty()) throw ConfigError("--set '" + ov + "': empty component in key '" + key + "'");
  }
  YAML::Node v;
  try {
    v = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    throw ConfigError("--set '" + ov + "': value is not valid YAML: " + e.msg);
  }
  if (!v || v.IsNull()) v.reset(YAML::Node(std::string()));
  v.reset(without_marks(v));
  if (!root || root.IsNull()) root.reset(YAML::Node(YAML::NodeType::Map));
  // Walk with reset(), never `cur = next`: yaml-cpp's Node::operator= assigns the referenced
  // node's content (it would overwrite the root with the section), it does not rebind.
  YAML::Node cur = root;
  std::string path;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    path += (path.empty() ? "" : ".") + parts[i];
    YAML::Node next = cur[parts[i]];
    if (!next || next.IsNull()) {
      cur[parts[i]] = YAML::Node(YAML::NodeType::Map);
      next = cur[parts[i]];
    } else if (!next.IsMap()) {
      throw ConfigError("--set '" + ov + "': key '" + path + "' is not a mapping");
    }
    cur.reset(next);
  }
  cur[parts.back()] = v;
}

Config parse(YAML::Node root, const Context& ctx, const std::vector<std::string>& overrides) {
  for (const auto& ov : overrides) apply_override(root, ov);
  Config c;
  c.file = ctx.origin;
  MapReader r(root, "", ctx);
  detail::parse_lidar(r, c);
  detail::parse_terrain(r, c);
  detail::parse_vehicle(r, c);
  detail::parse_daemon(r, c);
  detail::parse_egomotion(r, c);
  detail::parse_tracking(r, c);
  r.finish();
  detail::validate(ctx, c);
  return c;
}

}  // namespace

Config load_string(const std::string& yaml, const std::string& origin,
                   const std::filesystem::path& base_dir,
                   const std::vector<std::string>& overrides) {
  Context ctx{origin, base_dir};
  YAML::Node root = detail::load_document(yaml, origin);
  if (root && !root.IsNull() && !root.IsMap()) {
    throw ConfigError(origin + ": the configuration must be a YAML mapping");
  }
  return parse(root, ctx, overrides);
}

Config load_file(const std::filesystem::path& file, const std::vector<std::string>& overrides) {
  std::error_code ec;
  if (std::filesystem::exists(file, ec) && !std::filesystem::is_regular_file(file, ec)) {
    throw ConfigError(file.string() + ": not a regular file (a configuration file is wanted)");
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ConfigError(file.string() + ": cannot open configuration file");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError(file.string() + ": cannot read configuration file");
  const auto base = std::filesystem::absolute(file).parent_path();
  return load_string(ss.str(), file.string(), base, overrides);
}

}  // namespace terraind::config
