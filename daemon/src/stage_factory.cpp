// Builds the stages this build has (see stages.hpp). A capability that has not landed yet is
// reported as absent with the reason; the pipeline runs without it and says so.
#include "terraind/daemon/stage_factory.hpp"

namespace terraind::daemon {

Stages make_stages(const config::Config& /*cfg*/, const StageOptions& /*opt*/) {
  Stages s;
  s.absent.emplace_back("decode+assemble (Velodyne decoder and scan assembler not in this build)");
  s.absent.emplace_back("classify (terrain classifier not in this build)");
  s.absent.emplace_back("plan (planner not in this build)");
  s.absent.emplace_back("command (vehicle bus back-end not in this build)");
  return s;
}

}  // namespace terraind::daemon
