#include "twomr/core/json_reader.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "twomr/core/format.hpp"

namespace twomr::sim {

using nlohmann::json;

std::string describe_json_type(const nlohmann::json& value) {
  // protocol's envelope parser hands numbers beyond the double range over as this one-key object,
  // so that each field reader can name the field they were given for.
  if (value.is_object() && value.size() == 1 && value.contains("twomr:number_overflow")) {
    return "a number beyond the double range";
  }
  switch (value.type()) {
    case json::value_t::null: return "null";
    case json::value_t::object: return "an object";
    case json::value_t::array: return "an array";
    case json::value_t::string: return "a string";
    case json::value_t::boolean: return "a boolean";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
    case json::value_t::number_float: return "a number";
    default: return std::string("a ") + value.type_name();
  }
}

JsonValue::JsonValue(const nlohmann::json& value, std::string path, std::string name)
    : value_(&value), path_(std::move(path)), name_(std::move(name)) {}

void JsonValue::fail(const std::string& message) const { throw InputError(path_, name() + " " + message); }

double JsonValue::number() const {
  if (!value_->is_number()) fail("must be a number, not " + describe_json_type(*value_));
  const double x = value_->get<double>();
  if (!std::isfinite(x)) fail("must be finite, not " + format_number(x));
  return x;
}

double JsonValue::positive() const {
  const double x = number();
  if (!(x > 0)) fail("must be > 0 (got " + format_number(x) + ")");
  return x;
}

double JsonValue::at_least(double minimum) const {
  const double x = number();
  if (!(x >= minimum)) fail("must be >= " + format_number(minimum) + " (got " + format_number(x) + ")");
  return x;
}

long long JsonValue::integer() const {
  // Integers above 2^53 cannot all be told apart as doubles, which is how some writers send them.
  constexpr double kLargest = 9.0e15;
  if (value_->is_number_unsigned()) {
    const auto u = value_->get<unsigned long long>();
    if (u > static_cast<unsigned long long>(kLargest)) fail("is too large (at most 9e15)");
    return static_cast<long long>(u);
  }
  if (value_->is_number_integer()) {
    const auto i = value_->get<long long>();
    if (i < -static_cast<long long>(kLargest)) fail("is too small (at least -9e15)");
    return i;
  }
  if (value_->is_number_float()) {
    const double x = number();
    if (std::floor(x) != x || std::fabs(x) > kLargest) fail("must be an integer (got " + format_number(x) + ")");
    return static_cast<long long>(x);
  }
  fail("must be an integer, not " + describe_json_type(*value_));
}

long long JsonValue::integer_at_least(long long minimum) const {
  const long long n = integer();
  if (n < minimum) fail("must be an integer >= " + std::to_string(minimum) + " (got " + std::to_string(n) + ")");
  return n;
}

bool JsonValue::boolean() const {
  if (!value_->is_boolean()) fail("must be true or false, not " + describe_json_type(*value_));
  return value_->get<bool>();
}

std::string JsonValue::string() const {
  if (!value_->is_string()) fail("must be a string, not " + describe_json_type(*value_));
  return value_->get<std::string>();
}

std::string JsonValue::nonempty_string() const {
  std::string text = string();
  if (text.empty()) fail("must not be empty");
  return text;
}

std::size_t JsonValue::one_of(const std::vector<std::string>& names, std::string_view what) const {
  const std::string text = string();
  const auto it = std::find(names.begin(), names.end(), text);
  if (it == names.end()) throw InputError(path_, unknown_name_message(what, text, names));
  return static_cast<std::size_t>(it - names.begin());
}

std::vector<JsonValue> JsonValue::elements(std::string_view of, std::optional<std::size_t> size) const {
  const std::string expected =
      "must be an array of " + (size ? std::to_string(*size) + " " : std::string()) + std::string(of);
  if (!value_->is_array()) fail(expected + ", not " + describe_json_type(*value_));
  if (size && value_->size() != *size) fail(expected + " (got " + std::to_string(value_->size()) + ")");
  std::vector<JsonValue> out;
  out.reserve(value_->size());
  for (std::size_t i = 0; i < value_->size(); ++i) {
    out.emplace_back((*value_)[i], name() + "[" + std::to_string(i) + "]");
  }
  return out;
}

JsonReader::JsonReader(const nlohmann::json& object, std::string path, std::string name)
    : value_(object, std::move(path), std::move(name)) {
  if (!object.is_object()) value_.fail("must be an object, not " + describe_json_type(object));
  known_.reserve(std::max<std::size_t>(8, object.size()));
}

JsonReader::JsonReader(const JsonValue& value) : JsonReader(value.json(), value.path(), value.name()) {}

std::string JsonReader::field(std::string_view key) const {
  return path().empty() ? std::string(key) : path() + "." + std::string(key);
}

JsonReader& JsonReader::alias(std::string_view key, std::string_view field, std::string_view why) {
  aliases_.push_back({key, field, why});
  return *this;
}

std::optional<JsonValue> JsonReader::find(std::string_view key) {
  known(key);
  const auto it = value_.json().find(key);
  if (it == value_.json().end()) return std::nullopt;
  return JsonValue(*it, field(key));
}

JsonValue JsonReader::required(std::string_view key) {
  if (auto value = find(key)) return *value;
  std::string message = field(key) + " is required";
  for (const Alias& alias : aliases_) {
    if (alias.field == key && contains(alias.key)) {
      message += " (" + hint_for(alias) + ")";
      break;
    }
  }
  throw InputError(field(key), message);
}

void JsonReader::known(std::string_view key) {
  if (std::find(known_.begin(), known_.end(), key) == known_.end()) known_.push_back(key);
}

std::string JsonReader::hint_for(const Alias& alias) const {
  std::string hint = "'";
  hint.append(alias.key).append("' is not a field here: did you mean '").append(alias.field).append("'?");
  if (!alias.why.empty()) hint.append(" ").append(alias.why);
  return hint;
}

void JsonReader::finish() const {
  for (auto it = value_.json().begin(); it != value_.json().end(); ++it) {
    const std::string& key = it.key();
    if (std::find(known_.begin(), known_.end(), key) != known_.end()) continue;
    for (const Alias& alias : aliases_) {
      if (alias.key == key) throw InputError(field(key), "unknown field '" + key + "' (" + hint_for(alias) + ")");
    }
    throw InputError(field(key), unknown_name_message("field", key, std::vector<std::string>(known_.begin(), known_.end())));
  }
}

}  // namespace twomr::sim
