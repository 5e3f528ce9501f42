#pragma once
#include <stdexcept>
#include <string>
#include <utility>

namespace twomr::sim {

// A user input error (bad parameter, bad scenario field, malformed bond graph). `field` names what
// is wrong, as a path such as "robots[2].params.m" or "elements[4](I:m_x).params.I"; the server
// maps it to JSON-RPC -32602 with data = field.
class InputError : public std::invalid_argument {
 public:
  InputError(std::string field, const std::string& message)
      : std::invalid_argument(message), field_(std::move(field)) {}
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

}  // namespace twomr::sim
