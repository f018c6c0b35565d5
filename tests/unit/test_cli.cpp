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
