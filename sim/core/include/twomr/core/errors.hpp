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

  // The same error seen from `prefix` ("solver", "robots[1]"): the field becomes prefix.field, and a
  // message that starts with the old field name starts with the new one.
  InputError within(const std::string& prefix) const {
    if (prefix.empty()) return *this;
    const std::string field = field_.empty() ? prefix : prefix + "." + field_;
    std::string message = what();
    // Only a whole name: the field "t" does not start the message "this robot has ...".
    const bool named = !field_.empty() && message.compare(0, field_.size(), field_) == 0 &&
                       (message.size() == field_.size() || message[field_.size()] == ' ' ||
                        message[field_.size()] == ':');
    if (named) message = field + message.substr(field_.size());
    return InputError(field, message);
  }

 private:
  std::string field_;
};

}  // namespace twomr::sim
