#include <gtest/gtest.h>

#include <array>

#include "terraind/daemon/args.hpp"

using terraind::cli::Args;
using terraind::cli::UsageError;

namespace {
Args make() {
  return Args("demo", "demo command",
              {{.name = "config", .required = true, .value_name = "FILE", .help = "config"},
               {.name = "set", .repeatable = true, .value_name = "K=V", .help = "override"},
               {.name = "realtime", .takes_value = false, .help = "pace"},
               {.name = "seed", .value_name = "N", .help = "seed"}});
}
}  // namespace

TEST(Cli, ParsesValuesFlagsAndRepeats) {
  std::array<const char*, 10> argv = {"terraind", "demo",   "--config", "a.yaml", "--set",
                                      "x.y=1",    "--set=z=2", "--realtime", "--seed", "7"};
  Args a = make();
  ASSERT_TRUE(a.parse(static_cast<int>(argv.size()), const_cast<char**>(argv.data()), 2));
  EXPECT_EQ(a.get("config"), "a.yaml");
  EXPECT_EQ(a.all("set"), (std::vector<std::string>{"x.y=1", "z=2"}));
  EXPECT_TRUE(a.has("realtime"));
  EXPECT_EQ(a.get_int("seed", 0, 0, 100), 7);
}

TEST(Cli, RejectsUnknownMissingAndMalformed) {
  {
    std::array<const char*, 5> argv = {"terraind", "demo", "--config", "a", "--bogus"};
    Args a = make();
    try {
      (void)a.parse(5, const_cast<char**>(argv.data()), 2);
      FAIL();
    } catch (const UsageError& e) {
      EXPECT_NE(std::string(e.what()).find("--bogus"), std::string::npos);
    }
  }
  {
    std::array<const char*, 3> argv = {"terraind", "demo", "--realtime"};
    Args a = make();
    EXPECT_THROW((void)a.parse(3, const_cast<char**>(argv.data()), 2), UsageError);
  }
  {
    std::array<const char*, 6> argv = {"terraind", "demo", "--config", "a", "--seed", "x1"};
    Args a = make();
    ASSERT_TRUE(a.parse(6, const_cast<char**>(argv.data()), 2));
    EXPECT_THROW((void)a.get_int("seed", 0, 0, 100), UsageError);
  }
}

TEST(Cli, AForgottenValueIsNotTakenFromTheNextOption) {
  auto message = [](std::vector<const char*> argv) {
    Args a = make();
    try {
      (void)a.parse(static_cast<int>(argv.size()), const_cast<char**>(argv.data()), 2);
    } catch (const UsageError& e) {
      return std::string(e.what());
    }
    return std::string("<no error>");
  };
  // `--config --realtime` would have read a file called "--realtime"
  const std::string next = message({"terraind", "demo", "--config", "--realtime"});
  EXPECT_NE(next.find("'--config' needs a value (FILE), got the option '--realtime'"), std::string::npos) << next;
  // `--config=` would have named the current directory's nothing
  const std::string empty = message({"terraind", "demo", "--config="});
  EXPECT_NE(empty.find("'--config' needs a value (FILE), got an empty one"), std::string::npos) << empty;
  EXPECT_NE(message({"terraind", "demo", "--config", ""}).find("empty"), std::string::npos);
  // A value that really begins with -- is given inline.
  std::array<const char*, 3> argv = {"terraind", "demo", "--config=--odd.yaml"};
  Args a = make();
  ASSERT_TRUE(a.parse(3, const_cast<char**>(argv.data()), 2));
  EXPECT_EQ(a.get("config"), "--odd.yaml");
}
