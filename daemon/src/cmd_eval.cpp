// Placeholder until this subcommand lands; replaced by its implementation.
#include <iostream>

#include "terraind/daemon/commands.hpp"

namespace terraind::cmd {

int eval(int /*argc*/, char** /*argv*/) {
  std::cerr << "terraind eval: not available in this build yet\n";
  return 3;
}

}  // namespace terraind::cmd
