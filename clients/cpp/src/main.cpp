// twomr-client: command-line JSON-RPC client for twomr-server (see `twomr-client --help`).
//
// Exit status: 0 success, 1 JSON-RPC error from the server, 2 bad command line or input file,
// 3 connection or I/O failure. Scripts rely on these, so every failure path maps to one of them.

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "twomr/clients/base64.hpp"
#include "twomr/clients/command_line.hpp"
#include "twomr/clients/rpc_connection.hpp"

namespace {

using json = nlohmann::json;
using twomr::clients::Mode;
using twomr::clients::Options;
using twomr::clients::RpcConnection;

constexpr int kExitRpcError = 1;
constexpr int kExitUsage = 2;
constexpr int kExitTransport = 3;

// Input files the user named (scenario) that cannot be used: exit 2, like a bad argument.
class InputFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Writing an output file failed: exit 3, like any other I/O failure.
class OutputFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

std::string Pretty(const json& value) {
  // Replace rather than throw on invalid UTF-8: showing the answer matters more than purity.
  return value.dump(2, ' ', false, json::error_handler_t::replace);
}

std::string Compact(const json& value) {
  return value.dump(-1, ' ', false, json::error_handler_t::replace);
}

json ReadScenarioFile(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw InputFileError("cannot read scenario file '" + path + "'");
  std::ostringstream text;
  text << file.rdbuf();
  json scenario;
  try {
    scenario = json::parse(text.str());
  } catch (const json::exception& error) {
    throw InputFileError("scenario file '" + path + "' is not valid JSON: " + error.what());
  }
  if (!scenario.is_object())
    throw InputFileError("scenario file '" + path + "' must hold an object");
  return scenario;
}

void WriteFile(const std::string& path, const std::string& bytes) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  if (!file) throw OutputFileError("cannot open '" + path + "' for writing");
  file.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  file.close();
  if (!file) throw OutputFileError("writing '" + path + "' failed");
}

// One line per robot: where it ended up, so a run with --json still says something useful.
void PrintScenarioSummary(const json& result) {
  const auto robots = result.find("robots");
  if (robots == result.end() || !robots->is_array()) return;
  for (const json& robot : *robots) {
    std::cout << robot.value("id", "?") << ": t = " << robot.value("t", result.value("t", 0.0))
              << " s, pose [X m, Y m, theta rad] = " << robot.value("pose", json::array()).dump()
              << "\n";
  }
}

int RunScenario(RpcConnection& connection, const Options& options) {
  json params = {{"scenario", ReadScenarioFile(options.scenario_file)}, {"trajectory", true}};
  if (options.png_path) {
    params["render"] = {{"width", options.width_px}, {"height", options.height_px}};
  }
  json result = connection.Call("scenario.run", params);
  if (!result.is_object()) {
    throw twomr::clients::TransportError("scenario.run result is not an object: " + result.dump());
  }

  if (options.png_path) {
    const auto png = result.find("png");
    if (png == result.end() || !png->is_string()) {
      throw twomr::clients::TransportError("scenario.run result carries no png string");
    }
    std::string bytes;
    try {
      bytes = twomr::clients::DecodeBase64(png->get_ref<const std::string&>());
    } catch (const std::invalid_argument& error) {
      throw twomr::clients::TransportError(std::string("scenario.run png: ") + error.what());
    }
    WriteFile(*options.png_path, bytes);
  }
  // The picture went to its own file (or was not asked for); base64 text helps no reader.
  result.erase("png");

  if (options.json_path) {
    WriteFile(*options.json_path, Pretty(result) + "\n");
    PrintScenarioSummary(result);
  } else {
    std::cout << Pretty(result) << "\n";
  }
  return 0;
}

// snapshot, restore, fork (docs/protocol.md "Durability").
int RunDurable(RpcConnection& connection, const Options& options) {
  if (options.mode == Mode::kSnapshot) {
    const json result = connection.Call("sim.snapshot", json{{"sim", options.sim}});
    const std::string text = result.at("snapshot").dump() + "\n";
    if (options.json_path) {
      WriteFile(*options.json_path, text);
    } else {
      std::cout << text;
    }
    return 0;
  }
  if (options.mode == Mode::kFork) {
    json params{{"sim", options.sim}};
    if (options.at_s) params["t"] = *options.at_s;
    std::cout << Pretty(connection.Call("sim.fork", params)) << "\n";
    return 0;
  }
  std::ifstream file(options.snapshot_file, std::ios::binary);
  if (!file) throw InputFileError("cannot read snapshot file '" + options.snapshot_file + "'");
  json snapshot;
  try {
    snapshot = json::parse(file);
  } catch (const json::exception& error) {
    throw InputFileError("snapshot file '" + options.snapshot_file + "' is not valid JSON: " + error.what());
  }
  // The file may hold sim.snapshot's whole result as well as the snapshot itself.
  if (snapshot.is_object() && snapshot.contains("snapshot") && !snapshot.contains("format")) {
    snapshot = snapshot["snapshot"];
  }
  std::cout << Pretty(connection.Call("sim.create", json{{"snapshot", snapshot}})) << "\n";
  return 0;
}

int Run(const Options& options) {
  const auto timeout =
      std::chrono::milliseconds(static_cast<long long>(options.timeout_s * 1000.0));
  RpcConnection connection(options.host, options.port, timeout);
  if (options.token_file) {
    std::string token;
    try {
      token = twomr::clients::ReadTokenFile(*options.token_file);
    } catch (const std::runtime_error& error) {
      throw InputFileError(error.what());
    }
    connection.Call("auth", json{{"token", token}});
  }
  if (options.mode == Mode::kScenario) return RunScenario(connection, options);
  if (options.mode == Mode::kSnapshot || options.mode == Mode::kRestore || options.mode == Mode::kFork) {
    return RunDurable(connection, options);
  }
  std::cout << Pretty(connection.Call(options.method, options.params)) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  Options options;
  try {
    options = twomr::clients::ParseCommandLine(args);
  } catch (const twomr::clients::UsageError& error) {
    std::cerr << "twomr-client: " << error.what() << "\n";
    if (error.show_usage()) std::cerr << "\n" << twomr::clients::UsageText();
    return kExitUsage;
  }
  if (options.mode == Mode::kHelp) {
    std::cout << twomr::clients::UsageText();
    return 0;
  }

  try {
    return Run(options);
  } catch (const twomr::clients::RpcError& error) {
    // A line for people, then the error object on one line for scripts.
    std::cerr << "twomr-client: server error " << error.code() << ": " << error.rpc_message();
    if (!error.data().is_null()) std::cerr << " (data: " << Compact(error.data()) << ")";
    std::cerr << "\n" << Compact(error.ToJson()) << "\n";
    return kExitRpcError;
  } catch (const InputFileError& error) {
    std::cerr << "twomr-client: " << error.what() << "\n";
    return kExitUsage;
  } catch (const twomr::clients::TransportError& error) {
    std::cerr << "twomr-client: " << error.what() << "\n";
    return kExitTransport;
  } catch (const OutputFileError& error) {
    std::cerr << "twomr-client: " << error.what() << "\n";
    return kExitTransport;
  } catch (const std::exception& error) {
    std::cerr << "twomr-client: " << error.what() << "\n";
    return kExitTransport;
  }
}
