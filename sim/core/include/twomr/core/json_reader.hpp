#pragma once
// The one reader of user JSON (scenario files, bond-graph files, JSON-RPC params). A JsonValue is
// a value with its field path ("robots[2].params.m"); a JsonReader is a cursor over one object
// that hands out its fields by name and, in finish(), refuses the keys nobody asked for, naming
// the nearest known one. Every error is an InputError whose field is the full path and whose
// message says what was expected and what came, with numbers in their shortest form.
#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "twomr/core/errors.hpp"

namespace twomr::sim {

// "a string", "an array", "null", ...: what a message says came instead of what was expected.
std::string describe_json_type(const nlohmann::json& value);

class JsonValue {
 public:
  // `path` "" is a top-level value, which messages call `name`.
  JsonValue(const nlohmann::json& value, std::string path, std::string name = "value");

  const nlohmann::json& json() const { return *value_; }
  const std::string& path() const { return path_; }
  // How messages name this value: its path, or the top-level name.
  const std::string& name() const { return path_.empty() ? name_ : path_; }
  // InputError(path, "<name> <message>").
  [[noreturn]] void fail(const std::string& message) const;

  double number() const;               // any finite number
  double positive() const;             // finite and > 0
  double at_least(double minimum) const;  // finite and >= minimum
  long long integer() const;           // 800 or 800.0; no fraction, within +-9e15
  long long integer_at_least(long long minimum) const;
  bool boolean() const;
  std::string string() const;
  std::string nonempty_string() const;
  // The index in `names` of this string; an unknown one is an InputError listing them (and the
  // nearest), `what` naming the kind ("drive", "preset").
  std::size_t one_of(const std::vector<std::string>& names, std::string_view what) const;

  // Arrays: the elements, each with its "[i]" path; a size, if given, must match (`of` says what
  // the array holds, for the message: "numbers", "robot specs").
  std::vector<JsonValue> elements(std::string_view of, std::optional<std::size_t> size = std::nullopt) const;
  template <std::size_t N>
  std::array<double, N> numbers() const {
    const std::vector<JsonValue> items = elements("numbers", N);
    std::array<double, N> out{};
    for (std::size_t i = 0; i < N; ++i) out[i] = items[i].number();
    return out;
  }

  // double (finite), long long, bool, std::string.
  template <class T>
  T get() const;

 private:
  const nlohmann::json* value_;
  std::string path_;
  std::string name_;
};

template <>
inline double JsonValue::get<double>() const { return number(); }
template <>
inline long long JsonValue::get<long long>() const { return integer(); }
template <>
inline bool JsonValue::get<bool>() const { return boolean(); }
template <>
inline std::string JsonValue::get<std::string>() const { return string(); }

class JsonReader {
 public:
  // The object at `path` ("" for the top level, which messages call `name`); anything but an
  // object is an InputError there.
  JsonReader(const nlohmann::json& object, std::string path, std::string name = "value");
  explicit JsonReader(const JsonValue& value);

  const std::string& path() const { return value_.path(); }
  // The path of one of its fields: "key" at the top level, else "path.key".
  std::string field(std::string_view key) const;

  // A key users write for `field` although it is not one here (sim.step's "duration" for "dt"):
  // finish() and a missing `field` name it as what was meant. `why` may add a reason.
  // The texts are kept as views, like the keys below: pass string literals.
  JsonReader& alias(std::string_view key, std::string_view field, std::string_view why = {});

  // Fields by name; asking for one makes it known, present or not. The reader keeps the key as a
  // view (requests are read thousands of times a second, and copies cost more than the reading):
  // keys must outlive the reader, as string literals do.
  std::optional<JsonValue> find(std::string_view key);
  JsonValue required(std::string_view key);
  template <class T>
  T required(std::string_view key) {
    return required(key).get<T>();
  }
  template <class T>
  std::optional<T> optional(std::string_view key) {
    if (auto value = find(key)) return value->get<T>();
    return std::nullopt;
  }
  template <class T>
  T optional(std::string_view key, T fallback) {
    if (auto value = find(key)) return value->get<T>();
    return fallback;
  }
  // A field that is itself an object.
  JsonReader object(std::string_view key) { return JsonReader(required(key)); }
  // A key that is a field but is read elsewhere (or ignored, like a comment).
  void known(std::string_view key);
  bool contains(std::string_view key) const { return value_.json().contains(key); }

  // Refuses the keys that were neither asked for nor declared known, naming the nearest field.
  void finish() const;

 private:
  struct Alias {
    std::string_view key, field, why;
  };
  std::string hint_for(const Alias& alias) const;

  JsonValue value_;
  std::vector<std::string_view> known_;
  std::vector<Alias> aliases_;
};

}  // namespace twomr::sim
