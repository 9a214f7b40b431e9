// gdem-run: runs a JSON protocol (docs/protocol.md) and writes its results to a directory.
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <string>

#include "gdem/core/minimum_image.hpp"
#include "gdem/protocol/protocol.hpp"
#include "gdem/protocol/runner.hpp"

namespace fs = std::filesystem;

namespace {
[[noreturn]] void usage(const char* why) {
  std::fprintf(
      stderr,
      "%s\nusage: gdem-run PROTOCOL.json [--out DIR]\n"
      "  runs the protocol's stages and writes DIR/summary.json, one CSV time series per\n"
      "  stage and DIR/state.json (default DIR: out/<protocol name>)\n"
      "exit status: 0 done, 1 run-time failure, 2 bad input, 3 an equilibrium not reached\n",
      why);
  std::exit(2);
}
}  // namespace

int main(int argc, char** argv) {
  fs::path protocol_file, out;
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    if (a == "--help" || a == "-h") usage("gdem-run");
    if (a == "--out") {
      if (++k >= argc) usage("--out needs a directory");
      out = argv[k];
    } else if (!a.empty() && a[0] == '-') {
      usage(("unknown option " + a).c_str());
    } else if (protocol_file.empty()) {
      protocol_file = a;
    } else {
      usage(("unexpected argument " + a).c_str());
    }
  }
  if (protocol_file.empty()) usage("no protocol given");
  if (out.empty()) out = fs::path("out") / protocol_file.stem();
  out = fs::absolute(out).lexically_normal();
  if (!out.has_filename()) out = out.parent_path();  // "DIR/" names DIR

  using namespace gdem;
  protocol::Protocol p;
  protocol::State initial;
  try {
    // Everything is read and checked before anything is written.
    p = protocol::read_protocol(protocol_file, out);
    initial = protocol::initial_state(p);
    if (p.particles.from) {
      double r_max = 0.0;
      for (double r : initial.radius) r_max = std::max(r_max, r);
      try {
        require_exact_minimum_image(initial.h, 2.0 * r_max + p.skin);
      } catch (const std::invalid_argument& e) {
        throw io::InputError(p.particles.after.empty() ? "$.particles.from" : "$.particles.after",
                             e.what());
      }
    }
  } catch (const io::InputError& e) {
    std::fprintf(stderr, "gdem-run: error in %s: %s\n", protocol_file.c_str(), e.what());
    return 2;
  }
  try {
    fs::create_directories(out);
    bool converged = true;
    const auto summary = protocol::run_protocol(p, std::move(initial), out, converged);
    std::fprintf(stderr, "gdem-run: %zu stages done, results in %s\n", summary["stages"].size(),
                 out.c_str());
    return converged ? 0 : 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gdem-run: error: %s\n", e.what());
    return 1;
  }
}
