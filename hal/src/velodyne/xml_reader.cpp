#include "xml_reader.hpp"

#include <cstdint>

namespace terraind::hal::velodyne::xml {

namespace {

constexpr int kMaxDepth = 64;

class Reader {
 public:
  explicit Reader(std::string_view t) : t_(t) {}

  Node document() {
    skip_misc();
    if (!starts_with("<")) error("no root element");
    Node root = element(0);
    skip_misc();
    if (pos_ != t_.size()) error("content after the root element");
    return root;
  }

 private:
  [[noreturn]] void error(const std::string& what) const {
    throw ParseError(what + " at line " + std::to_string(line_));
  }
  bool starts_with(std::string_view s) const { return t_.substr(pos_, s.size()) == s; }
  char peek() const { return pos_ < t_.size() ? t_[pos_] : '\0'; }
  void advance(std::size_t n = 1) {
    for (std::size_t i = 0; i < n && pos_ < t_.size(); ++i) {
      if (t_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }
  static bool space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }
  static bool name_char(char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
           c == '_' || c == '-' || c == '.' || c == ':';
  }
  void skip_space() {
    while (pos_ < t_.size() && space(t_[pos_])) advance();
  }
  void skip_until(std::string_view end) {
    const auto at = t_.find(end, pos_);
    if (at == std::string_view::npos) error("unterminated markup (expected '" + std::string(end) + "')");
    advance(at + end.size() - pos_);
  }
  /// Prolog and epilog: spaces, comments, <?...?>, <!DOCTYPE ...>.
  void skip_misc() {
    for (;;) {
      skip_space();
      if (starts_with("<?")) skip_until("?>");
      else if (starts_with("<!--")) skip_until("-->");
      else if (starts_with("<!DOCTYPE")) skip_until(">");
      else return;
    }
  }
  std::string name() {
    const std::size_t start = pos_;
    while (pos_ < t_.size() && name_char(t_[pos_])) advance();
    if (pos_ == start) error("expected a name");
    return std::string(t_.substr(start, pos_ - start));
  }
  void append_reference(std::string& out) {
    // at '&'
    const auto end = t_.find(';', pos_);
    if (end == std::string_view::npos || end - pos_ > 12) error("bad character reference");
    const std::string_view ref = t_.substr(pos_ + 1, end - pos_ - 1);
    if (ref == "lt") out += '<';
    else if (ref == "gt") out += '>';
    else if (ref == "amp") out += '&';
    else if (ref == "apos") out += '\'';
    else if (ref == "quot") out += '"';
    else if (ref.size() >= 2 && ref[0] == '#') {
      std::uint32_t v = 0;
      const bool hex = ref[1] == 'x';
      for (std::size_t i = hex ? 2 : 1; i < ref.size(); ++i) {
        const char c = ref[i];
        std::uint32_t d = 0;
        if (c >= '0' && c <= '9') d = static_cast<std::uint32_t>(c - '0');
        else if (hex && c >= 'a' && c <= 'f') d = static_cast<std::uint32_t>(c - 'a' + 10);
        else if (hex && c >= 'A' && c <= 'F') d = static_cast<std::uint32_t>(c - 'A' + 10);
        else error("bad character reference");
        v = v * (hex ? 16U : 10U) + d;
        if (v > 0x7F) error("only ASCII character references are supported");
      }
      out += static_cast<char>(v);
    } else {
      error("unknown entity '&" + std::string(ref) + ";'");
    }
    advance(end + 1 - pos_);
  }
  Node element(int depth) {
    if (depth > kMaxDepth) error("elements nested too deeply");
    Node n;
    n.line = line_;
    advance();  // '<'
    n.name = name();
    for (;;) {
      skip_space();
      if (starts_with("/>")) {
        advance(2);
        return n;
      }
      if (peek() == '>') {
        advance();
        break;
      }
      std::string key = name();
      skip_space();
      if (peek() != '=') error("expected '=' after attribute " + key);
      advance();
      skip_space();
      const char q = peek();
      if (q != '"' && q != '\'') error("attribute " + key + " is not quoted");
      advance();
      std::string value;
      while (pos_ < t_.size() && t_[pos_] != q) {
        if (t_[pos_] == '<') error("'<' in attribute " + key);
        if (t_[pos_] == '&') append_reference(value);
        else { value += t_[pos_]; advance(); }
      }
      if (pos_ >= t_.size()) error("unterminated attribute " + key);
      advance();
      n.attributes.emplace_back(std::move(key), std::move(value));
    }
    for (;;) {
      if (pos_ >= t_.size()) error("element <" + n.name + "> is not closed");
      const char c = t_[pos_];
      if (c == '<') {
        if (starts_with("</")) {
          advance(2);
          const std::string closing = name();
          if (closing != n.name) error("</" + closing + "> closes <" + n.name + ">");
          skip_space();
          if (peek() != '>') error("expected '>'");
          advance();
          return n;
        }
        if (starts_with("<!--")) { skip_until("-->"); continue; }
        if (starts_with("<?")) { skip_until("?>"); continue; }
        if (starts_with("<!")) error("CDATA and declarations inside elements are not supported");
        n.children.push_back(element(depth + 1));
      } else if (c == '&') {
        append_reference(n.text);
      } else {
        n.text += c;
        advance();
      }
    }
  }

  std::string_view t_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1;
};

}  // namespace

Node parse(std::string_view text) { return Reader(text).document(); }

}  // namespace terraind::hal::velodyne::xml
