// terraind render --grid PREFIX --out FILE.png
#include <iostream>

#include "terraind/daemon/args.hpp"
#include "terraind/daemon/commands.hpp"
#include "terraind/daemon/grid_files.hpp"

namespace terraind::cmd {

int render(int argc, char** argv) {
  cli::Args args("render", "render a grid (PREFIX.pgm/.yaml) as a colour PNG in the thesis' colours",
                 {{"grid", true, false, true, "PREFIX", "grid written by classify or replay"},
                  {"out", true, false, true, "FILE.png", "picture to write"},
                  {"scale", true, false, false, "N", "pixels per cell side (default 4)"}});
  if (!args.parse(argc, argv, 2)) return 0;
  const LabelGrid grid = files::read_grid_files(args.get("grid"));
  const int scale = static_cast<int>(args.get_int("scale", 4, 1, 32));
  files::write_grid_png(args.get("out"), grid, scale);
  std::cout << "wrote " << args.get("out") << " (" << grid.geometry.cells * scale << "x"
            << grid.geometry.cells * scale << ")\n";
  return 0;
}

}  // namespace terraind::cmd
