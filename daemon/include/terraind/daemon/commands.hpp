// Subcommands of the terraind binary. Each returns the process exit status.
// argv[0] is the program, argv[1] the subcommand name; options start at argv[2].
#pragma once

namespace terraind::cmd {

int run(int argc, char** argv);       // daemon/src/cmd_run.cpp
int replay(int argc, char** argv);    // daemon/src/cmd_replay.cpp
int record(int argc, char** argv);    // daemon/src/cmd_record.cpp
int decode(int argc, char** argv);    // daemon/src/cmd_decode.cpp
int classify(int argc, char** argv);  // daemon/src/cmd_classify.cpp
int train(int argc, char** argv);     // daemon/src/cmd_train.cpp
int eval(int argc, char** argv);      // daemon/src/cmd_eval.cpp
int render(int argc, char** argv);    // daemon/src/cmd_render.cpp

}  // namespace terraind::cmd
