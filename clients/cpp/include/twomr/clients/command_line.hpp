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
// shown to the user, after which the usage text follows.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Mode { kHelp, kCall, kScenario };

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
};

// `args` excludes the program name.
Options ParseCommandLine(const std::vector<std::string>& args);

std::string UsageText();

}  // namespace twomr::clients
