#include "result_output.hpp"

#include <fstream>
#include <iostream>

namespace twomr::cli {

bool write_result_text(const std::optional<std::string>& out_path, const std::string& text) {
  if (!out_path) {
    std::cout << text;
    std::cout.flush();
    return static_cast<bool>(std::cout);
  }
  std::ofstream out(*out_path, std::ios::binary | std::ios::trunc);
  out << text;
  // close() flushes: a full disk shows here, not in the stream's destructor where it would be lost.
  out.close();
  if (!out) {
    std::cerr << "twomr-sim: cannot write " << *out_path << "\n";
    return false;
  }
  return true;
}

}  // namespace twomr::cli
