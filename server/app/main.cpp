// twomr-server: see `twomr-server --help` and docs/protocol.md "Process".
#include <csignal>
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "twomr/server/config.hpp"
#include "twomr/server/server.hpp"

int main(int argc, char** argv) {
  // A client that vanishes mid-write must cost an error code, not the process.
  std::signal(SIGPIPE, SIG_IGN);
  twomr::server::CommandLine command_line;
  try {
    command_line = twomr::server::parse_command_line(std::vector<std::string>(argv + 1, argv + argc));
  } catch (const std::exception& e) {  // bad flag or unreadable token file
    std::cerr << "twomr-server: " << e.what() << "\n" << twomr::server::usage();
    return 2;
  }
  if (command_line.help) {
    std::cout << twomr::server::usage();
    return 0;
  }
  try {
    twomr::server::check_exposure(command_line.config);
  } catch (const std::exception& e) {  // an open port without a token, not asked for
    std::cerr << "twomr-server: " << e.what() << "\n";
    return 2;
  }
  try {
    twomr::server::Server server(std::move(command_line.config));
    server.start();
    server.run_until_signal([&server] {
      std::cout << "twomr-server listening on " << server.address() << std::endl;
    });
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "twomr-server: " << e.what() << "\n";
    return 1;
  }
}
