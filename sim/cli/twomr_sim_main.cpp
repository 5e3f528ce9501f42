// twomr-sim: runs a scenario file (docs/protocol.md "Scenario") and writes the result as JSON, in the
// shape scenario.run answers with: {name, t, robots: [robot state], trajectories: [...]}, or, when
// --out ends in .h5 or .hdf5, as HDF5 (docs/protocol.md "Result files: HDF5"; hdf5_result.hpp).
//
//   twomr-sim run SCENARIO.json [--out RESULT.json|RESULT.h5 [--h5-layout robots|columns]] [--threads N]
//                 [--png OUT.png [--width W] [--height H] [--title T]]
//   twomr-sim bondgraph run GRAPH.json [--inputs INPUTS.json] --duration T [--sample-dt DT] [--out RESULT.json]
//     (any bond graph: bondgraph_command.cpp)
//   twomr-sim replay LOG.json [--verify] [--out RESULT.json]     (replay.cpp)
//
// Exit status: 0 done, 1 the run failed (solver failure, output not writable, no picture could be
// drawn), 2 bad command line or bad scenario file (the message names the flag or the field, and
// the robot when the field is in one).
//
// Everything the command line decides is checked before the scenario runs: flags and their
// ranges, the scenario file (read, parsed, validated), the output files (writable, without
// creating them) and, with --png, the picture (size, layout, font, off-screen context). A long
// run must not end in an error that could have been reported before it started.
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "bondgraph_command.hpp"
#include "hdf5_result.hpp"
#include "twomr/render/errors.hpp"
#include "twomr/render/renderer.hpp"
#include "twomr/scene/tracks.hpp"
#include "twomr/protocol/shapes.hpp"
#include "twomr/scenario/json.hpp"
#include "twomr/scenario/simulation.hpp"
#include "twomr/scenario/thread_pool.hpp"
#include "replay.hpp"
#include "result_output.hpp"

#ifndef TWOMR_VERSION
#define TWOMR_VERSION "0.0.0"
#endif

namespace {

constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;

constexpr const char* kUsage =
    "usage: twomr-sim run SCENARIO.json [--out RESULT.json|RESULT.h5 [--h5-layout robots|columns]] [--threads N]\n"
    "                     [--png OUT.png [--width W] [--height H] [--title T]]\n"
    "       twomr-sim replay LOG.json [--verify] [--out RESULT.json]   (twomr-sim replay --help)\n"
    "\n"
    "Runs the scenario and writes the result JSON to RESULT.json (default: standard output).\n"
    "  --out FILE     where to write the result; a name ending in .h5 or .hdf5 gets HDF5\n"
    "  --h5-layout L  columns (default): a dataset per quantity for all robots, a row per robot\n"
    "                 in /ids order; robots: a group per robot, slow to write for many robots\n"
    "  --threads N    robots advance on N threads (default 1); the result does not depend on N\n"
    "  --png FILE     also draw the trajectories (top view) into FILE\n"
    "  --width W      picture width in pixels (default 800; with only --height, the scene's aspect)\n"
    "  --height H     picture height in pixels (default 800; with only --width, the scene's aspect)\n"
    "  --title T      the picture's caption (default the scenario's name; '' for none)\n"
    "\n"
    "   or: twomr-sim bondgraph run GRAPH.json [--inputs INPUTS.json] --duration T [--sample-dt DT] [--out RESULT.json]\n"
    "       (twomr-sim bondgraph --help)\n";

struct Options {
  std::string scenario_path;
  std::optional<std::string> out_path;
  std::optional<twomr::cli::Hdf5Layout> h5_layout;
  std::size_t threads = 1;
  std::optional<std::string> png_path;
  int width_px = 800;
  int height_px = 800;
  bool width_given = false;
  bool height_given = false;
  std::optional<std::string> title;
};

// A command line that cannot be run. Structural mistakes (no command, an unknown option) are
// followed by the usage text; a bad value is one line that names the flag and what it takes.
struct UsageError {
  std::string message;
  bool show_usage = true;
};

UsageError bad_value(std::string message) { return UsageError{std::move(message), false}; }

// The renderer's own limits, so the command line refuses exactly what it would refuse.
const twomr::render::RenderLimits kPictureLimits = twomr::render::RenderOptions{}.limits;

int parse_pixels(const std::string& flag, const std::string& text, int min_px, int max_px) {
  int pixels = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), pixels);
  if (error != std::errc{} || end != text.data() + text.size() || pixels < min_px ||
      pixels > max_px) {
    throw bad_value(flag + " takes an integer number of pixels from " + std::to_string(min_px) +
                    " to " + std::to_string(max_px) + ", not '" + text + "'");
  }
  return pixels;
}

Options parse_command_line(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty()) throw UsageError{"missing command"};
  if (args[0] == "-h" || args[0] == "--help") {
    std::cout << kUsage;
    std::exit(0);
  }
  if (args[0] != "run") throw UsageError{"unknown command '" + args[0] + "'"};
  Options options;
  std::optional<std::string> size_flag;  // the first of --width / --height / --title given
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& arg = args[i];
    auto value = [&]() -> const std::string& {
      if (i + 1 >= args.size()) throw UsageError{arg + " needs a value"};
      return args[++i];
    };
    auto path_value = [&]() -> const std::string& {
      const std::string& path = value();
      if (path.empty()) throw bad_value(arg + " needs a file name, not ''");
      return path;
    };
    if (arg == "--out") {
      options.out_path = path_value();
    } else if (arg == "--h5-layout") {
      const std::string& name = value();
      options.h5_layout = twomr::cli::hdf5_layout_named(name);
      if (!options.h5_layout) throw bad_value("--h5-layout takes robots or columns, not '" + name + "'");
    } else if (arg == "--threads") {
      const std::string& text = value();
      std::size_t threads = 0;
      const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), threads);
      if (error != std::errc{} || end != text.data() + text.size() || threads == 0 || threads > 1024) {
        throw bad_value("--threads takes an integer from 1 to 1024, not '" + text + "'");
      }
      options.threads = threads;
    } else if (arg == "--png") {
      options.png_path = path_value();
    } else if (arg == "--width") {
      options.width_px =
          parse_pixels(arg, value(), kPictureLimits.min_width_px, kPictureLimits.max_width_px);
      options.width_given = true;
      if (!size_flag) size_flag = arg;
    } else if (arg == "--height") {
      options.height_px =
          parse_pixels(arg, value(), kPictureLimits.min_height_px, kPictureLimits.max_height_px);
      options.height_given = true;
      if (!size_flag) size_flag = arg;
    } else if (arg == "--title") {
      options.title = value();
      if (!size_flag) size_flag = arg;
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
  if (size_flag && !options.png_path) {
    throw bad_value(*size_flag + (*size_flag == "--title" ? " sets the caption" : " sets the size") +
                    " of the picture: it needs --png OUT.png");
  }
  if (options.h5_layout && !(options.out_path && twomr::cli::is_hdf5_path(*options.out_path))) {
    throw bad_value("--h5-layout sets the layout of an HDF5 result: it needs --out RESULT.h5");
  }
  if (options.out_path && options.png_path && *options.out_path == *options.png_path) {
    throw bad_value("--out and --png both name '" + *options.out_path + "': give two files");
  }
  return options;
}

// The scenario file exists, is a file and can be read.
void check_input_file(const std::string& path) {
  struct stat info {};
  if (stat(path.c_str(), &info) != 0) {
    throw bad_value("cannot read SCENARIO.json '" + path + "': " + std::strerror(errno));
  }
  if (S_ISDIR(info.st_mode)) {
    throw bad_value("SCENARIO.json '" + path + "' is a directory, not a scenario file");
  }
  if (access(path.c_str(), R_OK) != 0) {
    throw bad_value("cannot read SCENARIO.json '" + path + "': " + std::strerror(errno));
  }
}

// `flag`'s file can be written: an existing file that is writable, or a new name in a writable
// directory. Nothing is created, so a command line refused later leaves no file behind.
void check_output_file(const std::string& flag, const std::string& path) {
  struct stat info {};
  if (stat(path.c_str(), &info) == 0) {
    if (S_ISDIR(info.st_mode)) throw bad_value(flag + " '" + path + "' is a directory, not a file");
    if (access(path.c_str(), W_OK) != 0) {
      throw bad_value(flag + ": cannot write '" + path + "': " + std::strerror(errno));
    }
    return;
  }
  if (errno != ENOENT) {
    throw bad_value(flag + ": cannot write '" + path + "': " + std::strerror(errno));
  }
  const std::size_t slash = path.find_last_of('/');
  const std::string directory =
      slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  if (stat(directory.c_str(), &info) != 0 || !S_ISDIR(info.st_mode)) {
    throw bad_value(flag + ": cannot write '" + path + "': directory '" + directory +
                    "' does not exist");
  }
  if (access(directory.c_str(), W_OK | X_OK) != 0) {
    throw bad_value(flag + ": cannot create '" + path + "' in '" + directory +
                    "': " + std::strerror(errno));
  }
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

// "width" -> "--width": render errors about the size are about the flags that set it.
std::string picture_flag(const std::string& field) {
  if (field == "width") return "--width";
  if (field == "height") return "--height";
  return "--png";
}

// Message and exit status of a failed picture. A backend failure (no libOSMesa, no font, no
// context) is the machine's, not the command line's.
int report_picture_error(const twomr::render::RenderError& e) {
  if (e.kind() == twomr::render::RenderErrorKind::backend) {
    std::cerr << "twomr-sim: --png: cannot draw the picture: " << e.field() << ": " << e.what()
              << "\n";
    return kExitFailed;
  }
  std::cerr << "twomr-sim: " << picture_flag(e.field()) << ": " << e.what() << "\n";
  return kExitUsage;
}

int run(const Options& options) {
  // The files first: they are named on the command line, so they are checked before the work.
  check_input_file(options.scenario_path);
  if (options.out_path) check_output_file("--out", *options.out_path);
  if (options.png_path) check_output_file("--png", *options.png_path);

  if (options.out_path && twomr::cli::is_hdf5_path(*options.out_path)) {
    try {
      twomr::cli::load_hdf5_writer();
    } catch (const twomr::cli::Hdf5Error& e) {
      std::cerr << "twomr-sim: --out " << *options.out_path << ": " << e.what() << "\n";
      return kExitFailed;
    }
  }

  std::ifstream in(options.scenario_path);
  if (!in) {
    std::cerr << "twomr-sim: cannot read " << options.scenario_path << "\n";
    return kExitUsage;
  }
  nlohmann::json document;
  twomr::sim::Scenario scenario;
  std::vector<twomr::sim::RobotParams> params;  // each robot's, resolved and validated
  try {
    document = nlohmann::json::parse(in);
    scenario = twomr::sim::parse_scenario(document);
    // Parameter values are checked when resolved; resolving them here reports a bad one before
    // anything is drawn or run, with the same field path the run would give.
    for (std::size_t i = 0; i < scenario.config.robots.size(); ++i) {
      params.push_back(twomr::sim::resolve_params(scenario.config.robots[i],
                                                  "robots[" + std::to_string(i) + "]"));
    }
    // Only the robots layout names a group after each robot; columns keeps the ids as strings.
    if (options.out_path && twomr::cli::is_hdf5_path(*options.out_path) &&
        options.h5_layout == twomr::cli::Hdf5Layout::robots) {
      for (std::size_t i = 0; i < scenario.config.robots.size(); ++i) {
        if (const auto why = twomr::cli::hdf5_unfit_id(scenario.config.robots[i].id)) {
          throw twomr::sim::InputError("robots[" + std::to_string(i) + "].id",
                                       "robot id '" + scenario.config.robots[i].id + "' cannot be written to " +
                                           *options.out_path + ": " + *why + " (the columns layout or a .json result can hold it)");
        }
      }
    }
  } catch (const nlohmann::json::exception& e) {
    // Includes numbers beyond double range (out_of_range 406) and NaN literals (parse_error 101).
    std::cerr << "twomr-sim: " << options.scenario_path << ": not valid JSON: " << e.what() << "\n";
    return kExitUsage;
  } catch (const twomr::sim::InputError& e) {
    std::cerr << "twomr-sim: " << options.scenario_path << ": " << e.field()
              << robot_context(e.field(), document) << ": " << e.what() << "\n";
    return kExitUsage;
  }

  // With --png, the picture is checked before the run: its size and layout (with each robot at
  // its start pose, in the scenario's world), the font, and the off-screen context, which loads libOSMesa. The context
  // is this thread's, so the picture after the run reuses it.
  std::optional<twomr::render::Renderer> renderer;
  twomr::render::RenderRequest request;
  if (options.png_path) {
    request.width_px = options.width_px;
    request.height_px = options.height_px;
    request.title = options.title.value_or(scenario.config.name);
    // Only one side given: the scene chooses the other.
    if (options.height_given && !options.width_given) {
      request.canvas = twomr::render::RenderRequest::Canvas::width_from_scene;
    } else if (options.width_given && !options.height_given) {
      request.canvas = twomr::render::RenderRequest::Canvas::height_from_scene;
    }
    try {
      renderer.emplace(twomr::render::RenderOptions{});
      std::vector<twomr::render::RobotTrack> start_poses;
      for (std::size_t i = 0; i < scenario.config.robots.size(); ++i) {
        const twomr::sim::RobotSpec& spec = scenario.config.robots[i];
        twomr::render::RobotTrack track;
        track.id = spec.id;
        track.x_m = {spec.pose[0]};
        track.y_m = {spec.pose[1]};
        track.theta_rad = {spec.pose[2]};
        track.wheel_distance_m = params[i].L;
        track.wheel_radius_m = params[i].rw;
        start_poses.push_back(std::move(track));
      }
      renderer->layout(request, twomr::render::Scene{std::move(start_poses), twomr::render::world_from(scenario.config.world)});
      renderer->prepare_thread();
    } catch (const twomr::render::RenderError& e) {
      return report_picture_error(e);
    }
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

  if (renderer) {
    try {
      const std::vector<std::uint8_t> png = renderer->render_png(
          request, twomr::render::scene_from(result, scenario));
      std::ofstream out(*options.png_path, std::ios::binary | std::ios::trunc);
      out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
      out.close();
      if (!out) {
        std::cerr << "twomr-sim: cannot write " << *options.png_path << "\n";
        return kExitFailed;
      }
    } catch (const twomr::render::RenderError& e) {
      return report_picture_error(e);
    }
  }

  if (options.out_path && twomr::cli::is_hdf5_path(*options.out_path)) {
    try {
      twomr::cli::write_hdf5_result_with_module(*options.out_path, result,
                                                {options.h5_layout.value_or(twomr::cli::Hdf5Layout::columns),
                                                 scenario.config.sample_dt_s, scenario.duration_s, "twomr-sim",
                                                 TWOMR_VERSION});
    } catch (const twomr::cli::Hdf5Error& e) {
      std::cerr << "twomr-sim: cannot write " << *options.out_path << ": " << e.what() << "\n";
      return kExitFailed;
    }
    return 0;
  }

  const std::string text = twomr::protocol::to_json(result).dump() + "\n";
  if (!twomr::cli::write_result_text(options.out_path, text)) return kExitFailed;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "replay") {
    try {
      return twomr::cli::replay_command(std::vector<std::string>(argv + 2, argv + argc));
    } catch (const std::exception& e) {
      std::cerr << "twomr-sim: " << e.what() << "\n";
      return kExitFailed;
    }
  }
  if (argc >= 2 && std::string(argv[1]) == "bondgraph") {
    return twomr::cli::bondgraph_main(std::vector<std::string>(argv + 2, argv + argc));
  }
  try {
    return run(parse_command_line(argc, argv));
  } catch (const UsageError& e) {
    std::cerr << "twomr-sim: " << e.message << "\n";
    if (e.show_usage) std::cerr << kUsage;
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "twomr-sim: " << e.what() << "\n";
    return kExitFailed;
  }
}
