// Placeholder until this subcommand lands; replaced by its implementation.
#include <iostream>

#include "terraind/daemon/commands.hpp"

namespace terraind::cmd {

int run(int /*argc*/, char** /*argv*/) {
  std::cerr << "terraind run: not available in this build yet\n";
  return 3;
}

}  // namespace terraind::cmd
