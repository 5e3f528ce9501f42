// twomr-sim: runs a scenario file (protocol.md "scenario") and writes the result as JSON, in the
// shape scenario.run answers with: {name, t, robots: [robot state], trajectories: [...]}.
//
//   twomr-sim run SCENARIO.json [--out RESULT.json] [--threads N] [--png OUT.png [--width W] [--height H]]
//
// Exit status: 0 done, 1 the run failed (solver failure, output not writable), 2 bad command line
// or bad scenario file (the message names the field, and the robot when the field is in one).
#include <unistd.h>

#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "twomr/render/errors.hpp"
#include "twomr/render/renderer.hpp"
#include "sim_tracks.hpp"
#include "twomr/protocol/shapes.hpp"
#include "twomr/scenario/json.hpp"
#include "twomr/scenario/simulation.hpp"
#include "twomr/scenario/thread_pool.hpp"

namespace {

constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;

constexpr const char* kUsage =
    "usage: twomr-sim run SCENARIO.json [--out RESULT.json] [--threads N] [--png OUT.png [--width W] [--height H]]\n"
    "\n"
    "Runs the scenario and writes the result JSON to RESULT.json (default: standard output).\n"
    "  --out FILE     where to write the result\n"
    "  --threads N    robots advance on N threads (default 1); the result does not depend on N\n"
    "  --png FILE     also draw the trajectories (top view) into FILE\n"
    "  --width W      picture width in pixels (default 800)\n"
    "  --height H     picture height in pixels (default 800)\n";

struct Options {
  std::string scenario_path;
  std::optional<std::string> out_path;
  std::size_t threads = 1;
  std::optional<std::string> png_path;
  int width_px = 800;
  int height_px = 800;
};

struct UsageError {
  std::string message;
};

Options parse_command_line(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty()) throw UsageError{"missing command"};
  if (args[0] == "-h" || args[0] == "--help") {
    std::cout << kUsage;
    std::exit(0);
  }
  if (args[0] != "run") throw UsageError{"unknown command '" + args[0] + "'"};
  Options options;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& arg = args[i];
    auto value = [&]() -> const std::string& {
      if (i + 1 >= args.size()) throw UsageError{arg + " needs a value"};
      return args[++i];
    };
    if (arg == "--out") {
      options.out_path = value();
    } else if (arg == "--threads") {
      const std::string& text = value();
      std::size_t threads = 0;
      const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), threads);
      if (error != std::errc{} || end != text.data() + text.size() || threads == 0 || threads > 1024) {
        throw UsageError{"--threads takes an integer from 1 to 1024, not '" + text + "'"};
      }
      options.threads = threads;
    } else if (arg == "--png") {
      options.png_path = value();
    } else if (arg == "--width" || arg == "--height") {
      const std::string& text = value();
      int pixels = 0;
      const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), pixels);
      if (error != std::errc{} || end != text.data() + text.size()) {
        throw UsageError{arg + " takes an integer number of pixels, not '" + text + "'"};
      }
      (arg == "--width" ? options.width_px : options.height_px) = pixels;
    } else if (arg == "-h" || arg == "--help") {
      std::cout << kUsage;
      std::exit(0);
    } else if (!arg.empty() && arg[0] == '-') {
      throw UsageError{"unknown option '" + arg + "'"};
    } else if (options.scenario_path.empty()) {
      options.scenario_path = arg;
    } else {
      throw UsageError{"unexpected argument '" + arg + "'"};
    }
  }
  if (options.scenario_path.empty()) throw UsageError{"missing SCENARIO.json"};
  return options;
}

// "robots[3].params.m" -> " (robot 'r4')" when robots[3] has a string id in the file.
std::string robot_context(const std::string& field, const nlohmann::json& scenario) {
  const std::string prefix = "robots[";
  if (field.rfind(prefix, 0) != 0) return "";
  std::size_t index = 0;
  const char* first = field.data() + prefix.size();
  const char* last = field.data() + field.size();
  const auto [end, error] = std::from_chars(first, last, index);
  if (error != std::errc{} || end == last || *end != ']') return "";
  if (!scenario.is_object() || !scenario.contains("robots") || !scenario["robots"].is_array()) return "";
  const auto& robots = scenario["robots"];
  if (index >= robots.size() || !robots[index].is_object()) return "";
  const auto it = robots[index].find("id");
  if (it == robots[index].end() || !it->is_string()) return "";
  return " (robot '" + it->get<std::string>() + "')";
}

// A one-line bar redrawn in place; only used when stderr is a terminal.
void draw_progress(double fraction) {
  constexpr int kWidth = 40;
  const int filled = static_cast<int>(fraction * kWidth + 0.5);
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.resize(kWidth, '.');
  std::fprintf(stderr, "\r[%s] %3d%%", bar.c_str(), static_cast<int>(fraction * 100 + 0.5));
  if (fraction >= 1.0) std::fputc('\n', stderr);
  std::fflush(stderr);
}

int run(const Options& options) {
  std::ifstream in(options.scenario_path);
  if (!in) {
    std::cerr << "twomr-sim: cannot read " << options.scenario_path << "\n";
    return kExitUsage;
  }
  nlohmann::json document;
  twomr::sim::Scenario scenario;
  try {
    document = nlohmann::json::parse(in);
    scenario = twomr::sim::parse_scenario(document);
  } catch (const nlohmann::json::exception& e) {
    // Includes numbers beyond double range (out_of_range 406) and NaN literals (parse_error 101).
    std::cerr << "twomr-sim: " << options.scenario_path << ": not valid JSON: " << e.what() << "\n";
    return kExitUsage;
  } catch (const twomr::sim::InputError& e) {
    std::cerr << "twomr-sim: " << options.scenario_path << ": " << e.field()
              << robot_context(e.field(), document) << ": " << e.what() << "\n";
    return kExitUsage;
  }

  std::unique_ptr<twomr::sim::ThreadPool> pool;
  // The calling thread takes part in the work, so N threads need N - 1 workers.
  if (options.threads > 1) pool = std::make_unique<twomr::sim::ThreadPool>(options.threads - 1);
  std::function<void(double)> progress;
  if (isatty(STDERR_FILENO) != 0) progress = draw_progress;

  twomr::sim::ScenarioResult result;
  try {
    result = twomr::sim::run_scenario(scenario, pool.get(), progress);
  } catch (const twomr::sim::InputError& e) {
    // Checks that need the whole scenario (e.g. parameters that only fail together) land here.
    if (progress) std::fputc('\n', stderr);
    std::cerr << "twomr-sim: " << options.scenario_path << ": " << e.field()
              << robot_context(e.field(), document) << ": " << e.what() << "\n";
    return kExitUsage;
  } catch (const twomr::sim::SolverError& e) {
    if (progress) std::fputc('\n', stderr);
    std::cerr << "twomr-sim: solver failure: " << e.what() << "\n";
    return kExitFailed;
  }

  if (options.png_path) {
    try {
      twomr::render::RenderRequest request;
      request.width_px = options.width_px;
      request.height_px = options.height_px;
      request.title = result.name;
      const twomr::render::Renderer renderer{twomr::render::RenderOptions{}};
      const std::vector<std::uint8_t> png =
          renderer.render_png(request, twomr::render::tracks_from(result.trajectories, scenario.config.robots));
      std::ofstream out(*options.png_path, std::ios::binary | std::ios::trunc);
      out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
      out.close();
      if (!out) {
        std::cerr << "twomr-sim: cannot write " << *options.png_path << "\n";
        return kExitFailed;
      }
    } catch (const twomr::render::RenderError& e) {
      std::cerr << "twomr-sim: cannot draw the picture: " << e.field() << ": " << e.what() << "\n";
      return e.kind() == twomr::render::RenderErrorKind::backend ? kExitFailed : kExitUsage;
    }
  }

  const std::string text = twomr::protocol::to_json(result).dump() + "\n";
  if (options.out_path) {
    std::ofstream out(*options.out_path, std::ios::binary | std::ios::trunc);
    out << text;
    out.close();
    if (!out) {
      std::cerr << "twomr-sim: cannot write " << *options.out_path << "\n";
      return kExitFailed;
    }
  } else {
    std::cout << text;
    std::cout.flush();
    if (!std::cout) return kExitFailed;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(parse_command_line(argc, argv));
  } catch (const UsageError& e) {
    std::cerr << "twomr-sim: " << e.message << "\n" << kUsage;
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "twomr-sim: " << e.what() << "\n";
    return kExitFailed;
  }
}
