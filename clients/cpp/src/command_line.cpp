#include "twomr/clients/command_line.hpp"

#include <charconv>
#include <cmath>
#include <string_view>

namespace twomr::clients {
namespace {

using json = nlohmann::json;

// A bad value of a named argument: the message says what it takes, no usage text needed.
UsageError BadValue(const std::string& message) {
  return UsageError(message, UsageError::Show::kMessageOnly);
}

// nlohmann's what() without its "[json.exception.parse_error.101] " prefix, which means nothing
// to a user, and on one line whatever the argument held.
std::string JsonErrorText(const json::exception& error) {
  std::string text = error.what();
  if (text.starts_with("[json.exception.")) {
    if (const auto end = text.find("] "); end != std::string::npos) text.erase(0, end + 2);
  }
  for (char& c : text) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return text;
}

template <typename Integer>
Integer ParseInteger(std::string_view option, const std::string& text, Integer low, Integer high) {
  Integer value{};
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size() || value < low || value > high) {
    throw BadValue(std::string(option) + " expects an integer in [" + std::to_string(low) + ", " +
                   std::to_string(high) + "], got '" + text + "'");
  }
  return value;
}

double ParseSeconds(std::string_view option, const std::string& text) {
  std::size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(value) || value < 0) {
    throw BadValue(std::string(option) + " expects a number of seconds >= 0, got '" + text + "'");
  }
  return value;
}

}  // namespace

std::string UsageText() {
  return R"(usage:
  twomr-client [OPTIONS] call METHOD [PARAMS_JSON]
  twomr-client [OPTIONS] scenario FILE.json [--png OUT.png] [--json OUT.json]
                                            [--width PX] [--height PX]
  twomr-client [OPTIONS] snapshot SIM [--json OUT.json]
  twomr-client [OPTIONS] restore SNAPSHOT.json
  twomr-client [OPTIONS] fork SIM [--at T]

Talks JSON-RPC 2.0 to twomr-server (one JSON message per line over TCP).

  call      sends METHOD with PARAMS_JSON (an object or array; omitted: no params) and prints
            the result as JSON on stdout.
  scenario  sends scenario.run with the scenario in FILE.json and trajectory: true (and
            render: {width, height} when --png is given); writes the result JSON to --json
            (default: stdout, without the image) and the decoded picture to --png.
  snapshot  sends sim.snapshot and writes the snapshot (a JSON value) to --json (default: stdout).
  restore   sends sim.create {snapshot} with the snapshot in SNAPSHOT.json (on this server or
            another of the same build) and prints {sim, t, robots}.
  fork      sends sim.fork: a new simulation equal to SIM at sim time T (--at, default now);
            prints {sim, t}.

options:
  --host H          server address (default 127.0.0.1)
  --port P          server port (default 7878)
  --token-file F    send auth with the first line of F before anything else
  --timeout S       seconds to wait for connecting and for each answer (default 120; 0: forever)
  --width PX, --height PX   picture size for --png (default 800 x 800)
  -h, --help        this text

examples (docs/protocol.md "sim.command"; SIM is what sim.create answered):
  twomr-client call sim.create '{"robots": [{"id": "r1", "drive": "voltage"}]}'
  twomr-client call sim.command '{"sim": "SIM", "robot": "r1", "velocity": [0.2, 0, 0.5], "frame": "body"}'
  twomr-client call sim.command '{"sim": "SIM", "robot": "r1", "waypoints": [[1, 0], [1, 1]],
                                  "speed": 0.3, "tolerance": 0.02}'
  twomr-client call sim.step '{"sim": "SIM", "dt": 8.0}'          # states show odometry, target
  twomr-client call sim.trajectory '{"sim": "SIM"}'               # events: waypoint, arrived
  twomr-client scenario scenarios/square-path.json --png square.png

exit status: 0 success, 1 the server answered with a JSON-RPC error (printed on stderr with
code, message and data), 2 bad command line or input file, 3 connection or I/O failure.
)";
}

Options ParseCommandLine(const std::vector<std::string>& args) {
  Options options;
  std::vector<std::string> positional;
  bool saw_size = false;

  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string arg = args[i];
    std::optional<std::string> inline_value;
    // "--port=7878" is accepted as well as "--port 7878".
    if (arg.starts_with("--")) {
      if (const auto equals = arg.find('='); equals != std::string::npos) {
        inline_value = arg.substr(equals + 1);
        arg.resize(equals);
      }
    }
    auto value = [&]() -> std::string {
      if (inline_value) return *inline_value;
      if (i + 1 >= args.size()) throw UsageError(arg + " needs a value");
      return args[++i];
    };

    if (arg == "-h" || arg == "--help") {
      options.mode = Mode::kHelp;
      return options;
    } else if (arg == "--host") {
      options.host = value();
      if (options.host.empty()) throw BadValue("--host must not be empty");
    } else if (arg == "--port") {
      options.port = ParseInteger<std::uint16_t>("--port", value(), 1, 65535);
    } else if (arg == "--token-file") {
      options.token_file = value();
    } else if (arg == "--timeout") {
      options.timeout_s = ParseSeconds("--timeout", value());
    } else if (arg == "--png") {
      options.png_path = value();
    } else if (arg == "--at") {
      options.at_s = ParseSeconds("--at", value());
    } else if (arg == "--json") {
      options.json_path = value();
    } else if (arg == "--width") {
      options.width_px = ParseInteger<int>("--width", value(), 1, 1 << 20);
      saw_size = true;
    } else if (arg == "--height") {
      options.height_px = ParseInteger<int>("--height", value(), 1, 1 << 20);
      saw_size = true;
    } else if (arg.size() > 1 && arg[0] == '-') {
      // PARAMS_JSON is an object or array, so nothing valid starts with '-'.
      throw UsageError("unknown option '" + arg + "'");
    } else {
      positional.push_back(args[i]);
    }
  }

  if (positional.empty()) throw UsageError("missing command (call or scenario)");
  const std::string& command = positional[0];
  if (command == "call") {
    if (positional.size() < 2) throw UsageError("call needs a METHOD");
    if (positional.size() > 3) throw UsageError("call takes METHOD and at most one PARAMS_JSON");
    options.mode = Mode::kCall;
    options.method = positional[1];
    if (positional.size() == 3) {
      try {
        options.params = json::parse(positional[2]);
      } catch (const json::exception& error) {
        // The position (line, column) is in nlohmann's message.
        throw BadValue("PARAMS_JSON for " + options.method +
                       " is not valid JSON: " + JsonErrorText(error));
      }
      // JSON-RPC 2.0: params is structured (object or array) or absent.
      if (!options.params->is_object() && !options.params->is_array()) {
        throw BadValue("PARAMS_JSON for " + options.method +
                       " must be a JSON object or array, got " + options.params->dump());
      }
    }
    if (options.png_path || options.json_path || saw_size) {
      throw UsageError("--png, --json, --width and --height only apply to scenario");
    }
  } else if (command == "snapshot" || command == "fork") {
    if (positional.size() != 2) throw UsageError(command + " takes exactly one SIM");
    options.mode = command == "snapshot" ? Mode::kSnapshot : Mode::kFork;
    options.sim = positional[1];
    if (options.png_path || saw_size || (options.json_path && command == "fork")) {
      throw UsageError("--png, --width and --height only apply to scenario, --json to scenario and snapshot");
    }
    if (options.at_s && command == "snapshot") throw UsageError("--at only applies to fork");
  } else if (command == "restore") {
    if (positional.size() != 2) throw UsageError("restore takes exactly one SNAPSHOT.json");
    options.mode = Mode::kRestore;
    options.snapshot_file = positional[1];
  } else if (command == "scenario") {
    if (positional.size() != 2) throw UsageError("scenario takes exactly one FILE.json");
    options.mode = Mode::kScenario;
    options.scenario_file = positional[1];
  } else {
    throw UsageError("unknown command '" + command + "' (expected call, scenario, snapshot, restore or fork)");
  }
  return options;
}

}  // namespace twomr::clients
