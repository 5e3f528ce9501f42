#pragma once
// `twomr-sim replay`: see replay.cpp.
#include <string>
#include <vector>

namespace twomr::cli {

// The arguments after "replay"; returns the exit status.
int replay_command(const std::vector<std::string>& args);

}  // namespace twomr::cli
