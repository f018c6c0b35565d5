#include "terraind/daemon/args.hpp"

#include <charconv>
#include <iostream>
#include <sstream>

namespace terraind::cli {

Args::Args(std::string command, std::string summary, std::vector<OptionSpec> specs)
    : command_(std::move(command)), summary_(std::move(summary)), specs_(std::move(specs)) {}

const OptionSpec* Args::find(const std::string& name) const {
  for (const auto& s : specs_) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

bool Args::parse(int argc, char** argv, int first) {
  for (int i = first; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << usage();
      return false;
    }
    if (a.rfind("--", 0) != 0) {
      throw UsageError(command_ + ": unexpected argument '" + a + "' (see --help)");
    }
    std::string name = a.substr(2);
    std::optional<std::string> inline_value;
    if (auto eq = name.find('='); eq != std::string::npos) {
      inline_value = name.substr(eq + 1);
      name.resize(eq);
    }
    const OptionSpec* spec = find(name);
    if (spec == nullptr) {
      throw UsageError(command_ + ": unknown option '--" + name + "' (see --help)");
    }
    if (!spec->repeatable && values_.count(name) != 0) {
      throw UsageError(command_ + ": option '--" + name + "' given more than once");
    }
    if (spec->takes_value) {
      std::string v;
      if (inline_value) {
        v = *inline_value;
      } else {
        if (i + 1 >= argc) {
          throw UsageError(command_ + ": option '--" + name + "' needs a value (" +
                           spec->value_name + ")");
        }
        v = argv[++i];
        // `--out --realtime`: the value was forgotten, the next option is no value
        if (v.rfind("--", 0) == 0 && v.size() > 2) {
          throw UsageError(command_ + ": option '--" + name + "' needs a value (" + spec->value_name +
                           "), got the option '" + v + "' (write --" + name + "=" + v + " if that is the value)");
        }
      }
      if (v.empty()) {
        throw UsageError(command_ + ": option '--" + name + "' needs a value (" + spec->value_name + "), got an empty one");
      }
      values_[name].push_back(v);
    } else {
      if (inline_value) {
        throw UsageError(command_ + ": option '--" + name + "' takes no value");
      }
      values_[name].push_back("");
    }
  }
  for (const auto& s : specs_) {
    if (s.required && values_.count(s.name) == 0) {
      throw UsageError(command_ + ": missing required option '--" + s.name + "' (see --help)");
    }
  }
  return true;
}

bool Args::has(const std::string& name) const { return values_.count(name) != 0; }

std::string Args::get(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end() || it->second.empty()) {
    throw UsageError(command_ + ": missing option '--" + name + "'");
  }
  return it->second.back();
}

std::optional<std::string> Args::opt(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end() || it->second.empty()) return std::nullopt;
  return it->second.back();
}

std::vector<std::string> Args::all(const std::string& name) const {
  auto it = values_.find(name);
  return it == values_.end() ? std::vector<std::string>{} : it->second;
}

long long Args::get_int(const std::string& name, long long def, long long lo, long long hi) const {
  auto v = opt(name);
  if (!v) return def;
  long long out = 0;
  const char* b = v->data();
  const char* e = b + v->size();
  auto [p, ec] = std::from_chars(b, e, out);
  if (ec != std::errc() || p != e) {
    throw UsageError(command_ + ": option '--" + name + "' expects an integer, got '" + *v + "'");
  }
  if (out < lo || out > hi) {
    throw UsageError(command_ + ": option '--" + name + "' out of range [" + std::to_string(lo) +
                     ", " + std::to_string(hi) + "]: " + *v);
  }
  return out;
}

std::string Args::usage() const {
  std::ostringstream o;
  o << "Usage: terraind " << command_;
  for (const auto& s : specs_) {
    o << ' ' << (s.required ? "" : "[") << "--" << s.name;
    if (s.takes_value) o << ' ' << s.value_name;
    o << (s.required ? "" : "]") << (s.repeatable ? " ..." : "");
  }
  o << "\n\n" << summary_ << "\n\nOptions:\n";
  for (const auto& s : specs_) {
    std::string left = "  --" + s.name + (s.takes_value ? " " + s.value_name : "");
    o << left;
    if (left.size() < 28) o << std::string(28 - left.size(), ' ');
    else o << "\n" << std::string(28, ' ');
    o << s.help << "\n";
  }
  o << "  --help                    show this text\n";
  return o.str();
}

}  // namespace terraind::cli
