#include "twomr/clients/command_line.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace twomr::clients {
namespace {

using Args = std::vector<std::string>;

TEST(CommandLine, CallWithDefaults) {
  const Options options = ParseCommandLine(Args{"call", "server.info", "{}"});
  EXPECT_EQ(options.mode, Mode::kCall);
  EXPECT_EQ(options.host, "127.0.0.1");
  EXPECT_EQ(options.port, 7878);
  EXPECT_FALSE(options.token_file.has_value());
  EXPECT_EQ(options.method, "server.info");
  ASSERT_TRUE(options.params.has_value());
  EXPECT_EQ(*options.params, nlohmann::json::object());
}

TEST(CommandLine, CallWithoutParamsSendsNone) {
  const Options options = ParseCommandLine(Args{"call", "sim.list"});
  EXPECT_FALSE(options.params.has_value());
}

TEST(CommandLine, GlobalOptionsInBothSpellings) {
  const Options options =
      ParseCommandLine(Args{"--host", "::1", "--port=9000", "--token-file", "/tmp/t", "--timeout",
                            "2.5", "call", "sim.step", R"({"sim": "s1", "dt": 0.5})"});
  EXPECT_EQ(options.host, "::1");
  EXPECT_EQ(options.port, 9000);
  EXPECT_EQ(options.token_file, "/tmp/t");
  EXPECT_DOUBLE_EQ(options.timeout_s, 2.5);
  EXPECT_EQ(options.params->at("dt"), 0.5);
}

TEST(CommandLine, Scenario) {
  const Options options =
      ParseCommandLine(Args{"scenario", "s.json", "--png", "o.png", "--json", "o.json", "--width",
                            "320", "--height", "200", "--port", "7000"});
  EXPECT_EQ(options.mode, Mode::kScenario);
  EXPECT_EQ(options.scenario_file, "s.json");
  EXPECT_EQ(options.png_path, "o.png");
  EXPECT_EQ(options.json_path, "o.json");
  EXPECT_EQ(options.width_px, 320);
  EXPECT_EQ(options.height_px, 200);
  EXPECT_EQ(options.port, 7000);
}

TEST(CommandLine, Help) {
  EXPECT_EQ(ParseCommandLine(Args{"--help"}).mode, Mode::kHelp);
  EXPECT_EQ(ParseCommandLine(Args{"call", "x", "-h"}).mode, Mode::kHelp);
  EXPECT_NE(UsageText().find("scenario FILE.json"), std::string::npos);
}

// Each message names what is wrong, so the user can fix it without reading the source.
void ExpectUsageError(const Args& args, const std::string& fragment) {
  try {
    ParseCommandLine(args);
    FAIL() << "accepted: " << ::testing::PrintToString(args);
  } catch (const UsageError& error) {
    EXPECT_NE(std::string(error.what()).find(fragment), std::string::npos)
        << "message '" << error.what() << "' lacks '" << fragment << "'";
  }
}

TEST(CommandLine, RejectsBadArguments) {
  ExpectUsageError({}, "missing command");
  ExpectUsageError({"fly"}, "unknown command 'fly'");
  ExpectUsageError({"call"}, "METHOD");
  ExpectUsageError({"call", "a", "{}", "{}"}, "at most one");
  ExpectUsageError({"call", "a", "{bad"}, "not valid JSON");
  ExpectUsageError({"call", "a", "42"}, "object or array");
  ExpectUsageError({"call", "a", "--png", "x.png"}, "only apply to scenario");
  ExpectUsageError({"scenario"}, "exactly one");
  ExpectUsageError({"--port", "0", "call", "a"}, "--port");
  ExpectUsageError({"--port", "65536", "call", "a"}, "--port");
  ExpectUsageError({"--port", "12x", "call", "a"}, "--port");
  ExpectUsageError({"--port"}, "--port needs a value");
  ExpectUsageError({"--timeout", "-1", "call", "a"}, "--timeout");
  ExpectUsageError({"--timeout", "nan", "call", "a"}, "--timeout");
  ExpectUsageError({"--bogus", "call", "a"}, "unknown option '--bogus'");
  ExpectUsageError({"scenario", "s.json", "--width", "0"}, "--width");
}

TEST(CommandLine, InvalidJsonIsOneLineNamingTheArgumentAndThePosition) {
  try {
    ParseCommandLine(Args{"call", "sim.step", "{\"dt\": 0.5,\n  oops}"});
    FAIL() << "invalid JSON accepted";
  } catch (const UsageError& error) {
    const std::string message = error.what();
    EXPECT_FALSE(error.show_usage()) << "the usage text would bury the one line that matters";
    EXPECT_NE(message.find("PARAMS_JSON for sim.step is not valid JSON"), std::string::npos)
        << message;
    // Where the parser gave up: the second line of the argument, at "oops".
    EXPECT_NE(message.find("line 2, column 3"), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    EXPECT_EQ(message.find("[json.exception"), std::string::npos) << message;
  }
}

TEST(CommandLine, BadValuesStandAloneAndStructuralMistakesShowTheUsage) {
  const auto shows_usage = [](const Args& args) {
    try {
      ParseCommandLine(args);
    } catch (const UsageError& error) {
      return error.show_usage();
    }
    ADD_FAILURE() << "accepted: " << ::testing::PrintToString(args);
    return false;
  };
  EXPECT_FALSE(shows_usage({"call", "a", "42"}));
  EXPECT_FALSE(shows_usage({"--port", "0", "call", "a"}));
  EXPECT_FALSE(shows_usage({"--timeout", "-1", "call", "a"}));
  EXPECT_FALSE(shows_usage({"scenario", "s.json", "--width", "0"}));
  EXPECT_TRUE(shows_usage({}));
  EXPECT_TRUE(shows_usage({"fly"}));
  EXPECT_TRUE(shows_usage({"--bogus", "call", "a"}));
  EXPECT_TRUE(shows_usage({"call"}));
}

}  // namespace
}  // namespace twomr::clients
