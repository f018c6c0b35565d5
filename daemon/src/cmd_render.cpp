// Placeholder until this subcommand lands; replaced by its implementation.
#include <iostream>

#include "terraind/daemon/commands.hpp"

namespace terraind::cmd {

int render(int /*argc*/, char** /*argv*/) {
  std::cerr << "terraind render: not available in this build yet\n";
  return 3;
}

}  // namespace terraind::cmd
