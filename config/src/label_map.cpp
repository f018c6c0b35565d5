#include "terraind/config/label_map.hpp"

#include <fstream>
#include <sstream>

#include "reader.hpp"

namespace terraind::config {

terrain::LabelMap load_label_map_string(const std::string& yaml, const std::string& origin) {
  const YAML::Node root = detail::load_document(yaml, origin);
  if (!root || !root.IsMap()) throw ConfigError(origin + ": a label map must be a YAML mapping");
  const detail::Context ctx{origin, {}};
  detail::MapReader r(root, "", ctx);
  terrain::LabelMap m;
  r.get("name", m.name);
  std::string def = "obstacle";
  r.get_enum("default", def, {"street", "rough", "obstacle", "ignore"});
  const std::int8_t dcode = def == "street" ? 1 : def == "rough" ? 2 : def == "obstacle" ? 3 : terrain::LabelMap::kIgnored;
  std::vector<bool> listed(65536, false);
  std::fill(m.terrain.begin(), m.terrain.end(), dcode);
  const std::pair<const char*, std::int8_t> sets[] = {
      {"street", 1}, {"rough", 2}, {"obstacle", 3}, {"ignore", terrain::LabelMap::kIgnored}};
  for (const auto& [key, code] : sets) {
    std::vector<int> ids;
    const bool given = r.get(key, ids, 0, 65535);
    r.require(given || code == terrain::LabelMap::kIgnored, key,
              "missing: a label map lists the class ids of street, rough and obstacle ([] for none)");
    for (int id : ids) {
      const auto u = static_cast<std::size_t>(id);
      if (listed[u]) r.fail(key, "class id " + std::to_string(id) + " is listed under two labels");
      listed[u] = true;
      m.terrain[u] = code;
    }
  }
  std::vector<int> pw;
  r.get("pointwise_ignore", pw, 0, 65535);
  for (int id : pw) m.pointwise_ignored[static_cast<std::size_t>(id)] = true;
  r.finish();
  return m;
}

terrain::LabelMap load_label_map(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ConfigError(file.string() + ": cannot open label map");
  std::ostringstream ss;
  ss << in.rdbuf();
  return load_label_map_string(ss.str(), file.string());
}

}  // namespace terraind::config
