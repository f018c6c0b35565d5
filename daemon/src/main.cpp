// terraind: one binary, subcommands (DESIGN.md "Command line").
#include <cstring>
#include <iostream>
#include <string_view>

#include "terraind/daemon/args.hpp"
#include "terraind/daemon/commands.hpp"

namespace {

struct Sub {
  const char* name;
  int (*fn)(int, char**);
  const char* help;
};

constexpr Sub kSubs[] = {
    {"run", terraind::cmd::run, "run the daemon on live sensors (--config FILE [--set k=v ...])"},
    {"replay", terraind::cmd::replay, "run the same pipeline on a pcap or a folder of scans"},
    {"record", terraind::cmd::record, "write the sensor's packets as received to a pcap file"},
    {"decode", terraind::cmd::decode, "decode a Velodyne pcap into KITTI-layout frame files"},
    {"classify", terraind::cmd::classify, "classify one KITTI-layout scan into points and a grid"},
    {"train", terraind::cmd::train, "learn the feature model from labelled scans"},
    {"eval", terraind::cmd::eval, "classify labelled scans and print the thesis' tables"},
    {"render", terraind::cmd::render, "render a grid (PREFIX.pgm/.yaml) as a colour PNG"},
};

void print_help() {
  std::cout << "Usage: terraind SUBCOMMAND [OPTIONS]\n\n"
               "Real-time MRF terrain classification for wheeled outdoor robots.\n\n"
               "Subcommands:\n";
  for (const auto& s : kSubs) {
    std::cout << "  " << s.name << std::string(10 - std::strlen(s.name), ' ') << s.help << "\n";
  }
  std::cout << "\nRun 'terraind SUBCOMMAND --help' for the options of one subcommand.\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    print_help();
    return 2;
  }
  const std::string_view sub = argv[1];
  if (sub == "--help" || sub == "-h" || sub == "help") {
    print_help();
    return 0;
  }
  for (const auto& s : kSubs) {
    if (sub == s.name) {
      try {
        return s.fn(argc, argv);
      } catch (const terraind::cli::UsageError& e) {
        std::cerr << "terraind: " << e.what() << "\n";
        return 2;
      } catch (const std::exception& e) {
        std::cerr << "terraind " << s.name << ": error: " << e.what() << "\n";
        return 1;
      }
    }
  }
  std::cerr << "terraind: unknown subcommand '" << sub << "' (see terraind --help)\n";
  return 2;
}
