// A small strict XML reader, enough for Velodyne's db.xml (boost serialization archives):
// elements, attributes, character data, the five predefined entities and numeric character
// references, comments, <?...?> and <!DOCTYPE>. No namespaces, no DTD processing, no CDATA.
// Anything else (mismatched tags, stray '<', text after the root) is an error with its line.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace terraind::hal::velodyne::xml {

struct ParseError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Node {
  std::string name;
  std::vector<std::pair<std::string, std::string>> attributes;
  std::string text;            ///< character data directly inside this element
  std::vector<Node> children;
  std::size_t line = 0;        ///< 1-based line of the start tag

  /// First child element of that name, or nullptr.
  [[nodiscard]] const Node* child(std::string_view n) const {
    for (const auto& c : children) {
      if (c.name == n) return &c;
    }
    return nullptr;
  }
};

/// Parses a whole document; returns its root element. Nesting deeper than 64 is rejected.
Node parse(std::string_view text);

}  // namespace terraind::hal::velodyne::xml
