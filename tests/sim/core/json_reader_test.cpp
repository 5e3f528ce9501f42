// The field-path JSON reader: paths, types, ranges, enums, and unknown keys with hints.
#include "twomr/core/json_reader.hpp"

#include <gtest/gtest.h>

#include <string>

namespace twomr::sim {
namespace {

using nlohmann::json;

// The InputError `f` throws (or a failure).
template <class F>
InputError error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no InputError thrown";
  return InputError("", "none");
}

TEST(JsonReader, ReadsFieldsByNameWithDefaults) {
  const json j = json::parse(R"({"dt": 0.25, "name": "x", "keep": true, "stride": 10.0})");
  JsonReader reader(j, "");
  EXPECT_EQ(reader.required<double>("dt"), 0.25);
  EXPECT_EQ(reader.required<std::string>("name"), "x");
  EXPECT_EQ(reader.optional<bool>("keep", false), true);
  EXPECT_EQ(reader.optional<bool>("trajectory", true), true);
  EXPECT_EQ(reader.required<long long>("stride"), 10);
  EXPECT_FALSE(reader.optional<double>("since").has_value());
  EXPECT_NO_THROW(reader.finish());
}

TEST(JsonReader, PathsOfNestedObjectsAndArrayElements) {
  const json j = json::parse(R"({"robots": [{"id": "a"}, {"id": "b", "pose": [0, "y", 0]}]})");
  JsonReader top(j, "scenario");
  const auto robots = top.required("robots").elements("robot specs");
  ASSERT_EQ(robots.size(), 2u);
  JsonReader second(robots[1]);
  EXPECT_EQ(second.path(), "scenario.robots[1]");
  EXPECT_EQ(second.field("pose"), "scenario.robots[1].pose");
  const InputError e = error_of([&] { second.required("pose").numbers<3>(); });
  EXPECT_EQ(e.field(), "scenario.robots[1].pose[1]");
  EXPECT_EQ(std::string(e.what()), "scenario.robots[1].pose[1] must be a number, not a string");
  EXPECT_EQ(error_of([&] { JsonReader(j, "").required("robots").numbers<3>(); }).field(), "robots");
}

TEST(JsonReader, NumbersAreFiniteAndInRange) {
  const json j = json::parse(R"({"neg": -0.1, "zero": 0, "text": "0.1", "none": null, "big": 1e308})");
  JsonReader reader(j, "");
  EXPECT_EQ(error_of([&] { reader.required("neg").positive(); }).what(), std::string("neg must be > 0 (got -0.1)"));
  EXPECT_EQ(error_of([&] { reader.required("zero").positive(); }).field(), "zero");
  EXPECT_EQ(reader.required("zero").at_least(0), 0.0);
  EXPECT_EQ(error_of([&] { reader.required("neg").at_least(0); }).what(), std::string("neg must be >= 0 (got -0.1)"));
  EXPECT_EQ(error_of([&] { reader.required("text").number(); }).what(),
            std::string("text must be a number, not a string"));
  EXPECT_EQ(error_of([&] { reader.required("none").number(); }).what(), std::string("none must be a number, not null"));
  EXPECT_EQ(reader.required("big").number(), 1e308);
  const json overflow = json::parse(R"({"twomr:number_overflow": "1e400"})");
  EXPECT_EQ(error_of([&] { JsonValue(overflow, "dt").number(); }).what(),
            std::string("dt must be a number, not a number beyond the double range"));
}

TEST(JsonReader, IntegersMayBeWrittenWithAPointButNotAFraction) {
  const json j = json::parse(R"({"a": 800, "b": 800.0, "c": 1.5, "d": "2", "e": 0})");
  JsonReader reader(j, "render");
  EXPECT_EQ(reader.required("a").integer(), 800);
  EXPECT_EQ(reader.required("b").integer(), 800);
  EXPECT_EQ(error_of([&] { reader.required("c").integer(); }).field(), "render.c");
  EXPECT_EQ(error_of([&] { reader.required("d").integer(); }).field(), "render.d");
  EXPECT_EQ(error_of([&] { reader.required("e").integer_at_least(1); }).what(),
            std::string("render.e must be an integer >= 1 (got 0)"));
}

TEST(JsonReader, EnumsListTheValidNames) {
  const json j = json::parse(R"({"drive": "voltage", "model": "lagrange", "kind": "newton-eular"})");
  JsonReader reader(j, "robots[0]");
  const std::vector<std::string> drives = {"torque", "voltage"};
  EXPECT_EQ(reader.required("drive").one_of(drives, "drive"), 1u);
  const InputError e = error_of([&] { reader.required("model").one_of({"bond-graph", "newton-euler"}, "model"); });
  EXPECT_EQ(e.field(), "robots[0].model");
  EXPECT_EQ(std::string(e.what()), "unknown model 'lagrange' (valid: bond-graph, newton-euler)");
  EXPECT_EQ(std::string(error_of([&] { reader.required("kind").one_of({"bond-graph", "newton-euler"}, "model"); }).what()),
            "unknown model 'newton-eular' (did you mean 'newton-euler'? valid: bond-graph, newton-euler)");
}

TEST(JsonReader, RequiredFieldsAreNamedByPath) {
  const json j = json::parse(R"({"robots": []})");
  JsonReader reader(j, "scenario");
  const InputError e = error_of([&] { reader.required("duration"); });
  EXPECT_EQ(e.field(), "scenario.duration");
  EXPECT_EQ(std::string(e.what()), "scenario.duration is required");
}

TEST(JsonReader, NotAnObjectIsAnErrorAtItsPath) {
  EXPECT_EQ(error_of([] { JsonReader(json::array(), "solver"); }).field(), "solver");
  const InputError top = error_of([] { JsonReader(json(3), "", "params"); });
  EXPECT_EQ(top.field(), "");
  EXPECT_EQ(std::string(top.what()), "params must be an object, not a number");
}

// sim.command's time is "at"; a scenario command's is "t". Both typos get the right name.
TEST(JsonReader, UnknownFieldsNameTheNearestKnownOne) {
  const json j = json::parse(R"({"sim": "s", "robot": "r", "torque": [0, 0, 0], "t": 1})");
  JsonReader reader(j, "");
  reader.required("sim");
  reader.required("robot");
  reader.find("torque");
  reader.find("voltage");
  reader.find("at");
  const InputError e = error_of([&] { reader.finish(); });
  EXPECT_EQ(e.field(), "t");
  EXPECT_EQ(std::string(e.what()), "unknown field 't' (did you mean 'at'? valid: at, robot, sim, torque, voltage)");

  const json far = json::parse(R"({"id": "a", "colour": "red"})");
  JsonReader robot(far, "robots[0]");
  robot.required("id");
  robot.known("pose");
  const InputError f = error_of([&] { robot.finish(); });
  EXPECT_EQ(f.field(), "robots[0].colour");
  EXPECT_EQ(std::string(f.what()), "unknown field 'colour' (valid: id, pose)");
}

// sim.step advances by "dt"; "duration" is sim.run's and scenario's word for a length of time.
TEST(JsonReader, AliasesHintTheFieldThatWasMeant) {
  const json j = json::parse(R"({"sim": "s", "duration": 1})");
  {
    JsonReader reader(j, "");
    reader.alias("duration", "dt");
    reader.required("sim");
    const InputError e = error_of([&] { reader.required("dt"); });
    EXPECT_EQ(e.field(), "dt");
    EXPECT_EQ(std::string(e.what()), "dt is required ('duration' is not a field here: did you mean 'dt'?)");
  }
  {
    const json both = json::parse(R"({"sim": "s", "dt": 1, "duration": 1})");
    JsonReader reader(both, "");
    reader.alias("duration", "dt", "sim.step advances by dt seconds");
    reader.required("sim");
    reader.required("dt");
    const InputError e = error_of([&] { reader.finish(); });
    EXPECT_EQ(e.field(), "duration");
    EXPECT_EQ(std::string(e.what()),
              "unknown field 'duration' ('duration' is not a field here: did you mean 'dt'? sim.step advances by dt "
              "seconds)");
  }
}

TEST(InputError, WithinPrefixesTheFieldAndTheNameThatStartsTheMessage) {
  const InputError rtol = InputError("rtol", "rtol must be finite and > 0 (got 0)").within("scenario.solver");
  EXPECT_EQ(rtol.field(), "scenario.solver.rtol");
  EXPECT_EQ(std::string(rtol.what()), "scenario.solver.rtol must be finite and > 0 (got 0)");
  const InputError t = InputError("t", "this robot has torque drive").within("commands[0]");
  EXPECT_EQ(t.field(), "commands[0].t");
  EXPECT_EQ(std::string(t.what()), "this robot has torque drive");
  const InputError top = InputError("", "scenario must be an object, not a string").within("scenario");
  EXPECT_EQ(top.field(), "scenario");
  EXPECT_EQ(InputError("m", "m").within("").field(), "m");
}

}  // namespace
}  // namespace twomr::sim
