#pragma once
// Argument parsing for twomr-client, kept free of I/O so it can be tested on its own.

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace twomr::clients {

// Bad command line: unknown option, missing value, invalid JSON argument. what() is the message
// shown to the user, one line. A structural mistake (no command, an unknown option) is followed by
// the usage text; a bad value (invalid JSON, a port out of range) is not, because the message
// already names the argument and what it takes, and pages of usage would bury it.
class UsageError : public std::runtime_error {
 public:
  enum class Show { kUsage, kMessageOnly };
  explicit UsageError(const std::string& message, Show show = Show::kUsage)
      : std::runtime_error(message), show_usage_(show == Show::kUsage) {}
  bool show_usage() const { return show_usage_; }

 private:
  bool show_usage_;
};

enum class Mode { kHelp, kCall, kScenario, kSnapshot, kRestore, kFork };

struct Options {
  std::string host = "127.0.0.1";
  std::uint16_t port = 7878;
  std::optional<std::string> token_file;
  double timeout_s = 120.0;  // per connect and per call; 0 waits forever

  Mode mode = Mode::kHelp;

  // call METHOD [JSON]
  std::string method;
  std::optional<nlohmann::json> params;  // absent: the request has no `params`

  // scenario FILE [--png P] [--json J] [--width W] [--height H]
  std::string scenario_file;
  std::optional<std::string> png_path;
  std::optional<std::string> json_path;
  int width_px = 800;
  int height_px = 800;

  // snapshot SIM [--json OUT.json] | restore SNAPSHOT.json | fork SIM [--at T]
  std::string sim;
  std::string snapshot_file;
  std::optional<double> at_s;
};

// `args` excludes the program name.
Options ParseCommandLine(const std::vector<std::string>& args);

std::string UsageText();

}  // namespace twomr::clients
