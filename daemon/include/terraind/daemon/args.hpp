// Minimal, strict command-line parsing shared by every subcommand.
// Unknown options, missing values and missing required options are errors that name
// the option; `--help` prints the usage text.
#pragma once

#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace terraind::cli {

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct OptionSpec {
  std::string name;         ///< without the leading "--"
  bool takes_value = true;  ///< false: a flag
  bool repeatable = false;  ///< may appear several times (values collected in order)
  bool required = false;
  std::string value_name;   ///< for the usage text, e.g. "FILE"
  std::string help;
};

class Args {
 public:
  /// Parses argv[first..argc). Throws UsageError naming the offending argument.
  Args(std::string command, std::string summary, std::vector<OptionSpec> specs);
  /// Returns false when --help was given (usage already printed to stdout).
  bool parse(int argc, char** argv, int first);

  [[nodiscard]] bool has(const std::string& name) const;
  [[nodiscard]] std::string get(const std::string& name) const;  ///< throws if absent
  [[nodiscard]] std::optional<std::string> opt(const std::string& name) const;
  [[nodiscard]] std::vector<std::string> all(const std::string& name) const;
  /// Integer option with range check; throws UsageError naming the option.
  [[nodiscard]] long long get_int(const std::string& name, long long def, long long lo,
                                  long long hi) const;
  [[nodiscard]] std::string usage() const;

 private:
  const OptionSpec* find(const std::string& name) const;
  std::string command_;
  std::string summary_;
  std::vector<OptionSpec> specs_;
  std::map<std::string, std::vector<std::string>> values_;
};

}  // namespace terraind::cli
