// gdem-run: runs a JSON protocol (docs/protocol.md) and writes its results to a directory.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <string>
#include <system_error>

#include "gdem/core/minimum_image.hpp"
#include "gdem/protocol/protocol.hpp"
#include "gdem/protocol/run_directory.hpp"
#include "gdem/protocol/runner.hpp"

namespace fs = std::filesystem;

namespace {
// Bad input (exit 2), named where it is: a JSON path in `file`, or a file itself (a path
// that does not start with '$', which the message already begins with).
int bad_input(const fs::path& file, const gdem::io::InputError& e) {
  if (e.path().empty() || e.path()[0] != '$')
    std::fprintf(stderr, "gdem-run: error: %s\n", e.what());
  else
    std::fprintf(stderr, "gdem-run: error in %s: %s\n", file.c_str(), e.what());
  return 2;
}

[[noreturn]] void usage(const char* why) {
  std::fprintf(
      stderr,
      "%s\nusage: gdem-run PROTOCOL.json [--out DIR]\n"
      "       gdem-run --resume DIR\n"
      "  runs the protocol's stages and writes DIR/summary.json, one CSV time series per\n"
      "  stage and DIR/state.json (default DIR: out/<protocol name>); DIR/checkpoint.json is\n"
      "  kept up to date (and written on SIGINT / SIGTERM) until the run ends; --resume DIR\n"
      "  continues from it, with the same results as an uninterrupted run; a fresh run first\n"
      "  removes what an earlier run left in DIR (its summary, states, time series, snapshots)\n"
      "exit status: 0 done, 1 run-time failure, 2 bad input, 3 an equilibrium not reached,\n"
      "  128 + signal: stopped by SIGINT or SIGTERM (resumable)\n",
      why);
  std::exit(2);
}
}  // namespace

int main(int argc, char** argv) {
  fs::path protocol_file, out;
  bool resume = false;
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    if (a == "--help" || a == "-h") usage("gdem-run");
    if (a == "--out" || a == "--resume") {
      if (++k >= argc || argv[k][0] == '\0') usage((a + " needs a directory").c_str());
      if (!out.empty()) usage("give one of --out and --resume, once");
      out = argv[k];
      resume = a == "--resume";
    } else if (!a.empty() && a[0] == '-') {
      usage(("unknown option " + a).c_str());
    } else if (protocol_file.empty()) {
      protocol_file = a;
    } else {
      usage(("unexpected argument " + a).c_str());
    }
  }
  if (resume && !protocol_file.empty()) usage("--resume DIR takes no protocol: DIR holds it");
  if (!resume && protocol_file.empty()) usage("no protocol given");
  if (out.empty()) out = fs::path("out") / protocol_file.stem();
  out = fs::absolute(out).lexically_normal();
  if (!out.has_filename()) out = out.parent_path();  // "DIR/" names DIR

  using namespace gdem;
  protocol::Protocol p;
  protocol::State initial;
  nlohmann::json source, checkpoint;
  try {
    // Everything is read and checked before anything is written.
    if (resume) {
      if (!fs::exists(protocol::checkpoint_path(out)) && fs::exists(out / "summary.json") &&
          io::read_json_file((out / "summary.json").string(), "summary").contains("final_state")) {
        std::fprintf(stderr, "gdem-run: the run in %s is complete: nothing to resume\n",
                     out.c_str());
        return 0;
      }
      protocol_file = protocol::checkpoint_path(out);  // (what errors below name)
      checkpoint = protocol::read_checkpoint(out);
      const auto& base = checkpoint["base_dir"];
      if (!base.is_string()) throw io::InputError("$.base_dir", "must be a string");
      try {
        p = protocol::parse_protocol(checkpoint["protocol"], base.get<std::string>(), out);
      } catch (const io::InputError& e) {  // (named where it is in the checkpoint)
        const std::string what = e.what(), at = e.path();
        if (at.empty() || at[0] != '$') throw;
        throw io::InputError("$.protocol" + at.substr(1), what.substr(at.size() + 2));
      }
    } else {
      const auto doc = io::read_json_file(protocol_file.string(), "protocol file");
      p = protocol::parse_protocol(doc, fs::absolute(protocol_file).parent_path(), out);
      source = {{"protocol", doc},
                {"base_dir", fs::absolute(protocol_file).parent_path().lexically_normal()}};
      initial = protocol::initial_state(p);
    }
    if (p.particles.from && !resume) {
      double r_max = 0.0;
      for (double r : initial.radius) r_max = std::max(r_max, r);
      const char* const source_key =
          p.particles.after.empty() ? "$.particles.from" : "$.particles.after";
      try {
        require_exact_minimum_image(initial.h, 2.0 * r_max + p.skin);
      } catch (const std::invalid_argument& e) {
        throw io::InputError(source_key, e.what());
      }
      if (const double dt = protocol::time_step(p, initial); !(dt > 0.0 && std::isfinite(dt)))
        throw io::InputError(source_key, "its smallest disc and kN give no time step (dt = " +
                                             io::JsonObject::num(dt) + ")");
    }
  } catch (const io::InputError& e) {
    return bad_input(protocol_file, e);
  }
  {
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec || !fs::is_directory(out)) {
      std::fprintf(stderr, "gdem-run: error: cannot make the results directory %s: %s\n",
                   out.c_str(),
                   (ec ? ec : std::make_error_code(std::errc::not_a_directory)).message().c_str());
      return 2;
    }
  }
  try {
    if (resume) {
      protocol::remove_temporaries(out);
    } else {
      const bool unfinished = fs::exists(protocol::checkpoint_path(out));
      // (the state this run starts from stays, wherever it lies)
      const fs::path keep = p.particles.from ? *p.particles.from : fs::path();
      if (const auto removed = protocol::clear_earlier_run(out, keep); !removed.empty()) {
        std::string names;
        for (std::size_t k = 0; k < removed.size() && k < 6; ++k)
          names += (k ? ", " : "") + removed[k];
        if (removed.size() > 6) names += ", ...";
        std::fprintf(
            stderr,
            "gdem-run: starting afresh in %s: removed %zu files of an earlier run there "
            "(%s)%s\n",
            out.c_str(), removed.size(), names.c_str(),
            unfinished ? "; it was unfinished: gdem-run --resume DIR would have continued it" : "");
      }
    }
    protocol::stop_on_signals();
    bool converged = true;
    if (resume)
      source = {{"protocol", checkpoint["protocol"]}, {"base_dir", checkpoint["base_dir"]}};
    const auto summary = protocol::run_protocol(p, std::move(initial), out, converged, source,
                                                resume ? &checkpoint : nullptr);
    std::fprintf(stderr, "gdem-run: %zu stages done, results in %s\n", summary["stages"].size(),
                 out.c_str());
    return converged ? 0 : 3;
  } catch (const protocol::Interrupted& e) {
    std::fprintf(stderr,
                 "gdem-run: %s by signal %d; the checkpoint is in %s: continue with\n"
                 "  gdem-run --resume %s\n",
                 e.what(), e.signal(), protocol::checkpoint_path(out).c_str(), out.c_str());
    return 128 + e.signal();
  } catch (const io::InputError& e) {
    return bad_input(protocol_file, e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gdem-run: error: %s\n", e.what());
    return 1;
  }
}
