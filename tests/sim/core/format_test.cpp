// The one number formatter (shortest round trip) and the name lists and hints of error messages.
#include "twomr/core/format.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>

namespace twomr::sim {
namespace {

double read_back(const std::string& text) {
  double value = 0;
  const auto result = std::from_chars(text.data(), text.data() + text.size(), value);
  EXPECT_EQ(result.ec, std::errc()) << text;
  EXPECT_EQ(result.ptr, text.data() + text.size()) << text;
  return value;
}

TEST(FormatNumber, TheIssuesExamples) {
  EXPECT_EQ(format_number(0.1), "0.1");
  EXPECT_EQ(format_number(4000060), "4000060");
  EXPECT_EQ(format_number(1e-7), "1e-07");
  EXPECT_EQ(format_number(0.25), "0.25");
  EXPECT_EQ(format_number(-3), "-3");
  EXPECT_EQ(format_number(3600), "3600");
  EXPECT_EQ(format_number(1e300), "1e+300");
  EXPECT_EQ(format_number(0.0), "0");
  EXPECT_EQ(format_number(-0.0), "-0");
  EXPECT_EQ(format_number(std::numeric_limits<double>::infinity()), "inf");
  EXPECT_EQ(format_number(-std::numeric_limits<double>::infinity()), "-inf");
  EXPECT_EQ(format_number(std::numeric_limits<double>::quiet_NaN()), "nan");
}

// Every finite double reads back bit for bit, from random bit patterns (all exponents) and from
// short decimals, which must also come back as the short text they were written as.
TEST(FormatNumber, RoundTripsBitForBit) {
  std::mt19937_64 random(20261217);
  int checked = 0;
  while (checked < 200000) {
    const double value = std::bit_cast<double>(random());
    if (!std::isfinite(value)) continue;
    const std::string text = format_number(value);
    ASSERT_EQ(std::bit_cast<std::uint64_t>(read_back(text)), std::bit_cast<std::uint64_t>(value)) << text;
    ++checked;
  }
  std::uniform_int_distribution<int> digits(0, 999999);
  std::uniform_int_distribution<int> exponent(-12, 12);
  for (int i = 0; i < 20000; ++i) {
    const std::string written = std::to_string(digits(random)) + "e" + std::to_string(exponent(random));
    const double value = read_back(written);
    const std::string text = format_number(value);
    EXPECT_EQ(read_back(text), value) << written;
    // Shortest: never more significant digits than the six the value was written with (the
    // digits of the mantissa without the zeros that only place the point).
    std::string mantissa;
    for (char c : text.substr(0, text.find('e'))) {
      if (c >= '0' && c <= '9') mantissa += c;
    }
    const std::size_t first = mantissa.find_first_not_of('0');
    const std::size_t last = mantissa.find_last_not_of('0');
    const std::size_t significant = first == std::string::npos ? 0 : last - first + 1;
    EXPECT_LE(significant, 6u) << written << " -> " << text;
  }
  for (double special : {std::numeric_limits<double>::min(), std::numeric_limits<double>::denorm_min(),
                         std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest(),
                         std::numeric_limits<double>::epsilon()}) {
    EXPECT_EQ(read_back(format_number(special)), special);
  }
}

TEST(Names, ListsAreSortedAndCommaSeparated) {
  EXPECT_EQ(list_names({"voltage", "torque"}), "torque, voltage");
  EXPECT_EQ(list_names({"b"}), "b");
  EXPECT_EQ(list_names({}), "");
}

TEST(Names, EditDistanceCountsTypos) {
  EXPECT_EQ(edit_distance("t", "at"), 1u);
  EXPECT_EQ(edit_distance("at", "at"), 0u);
  EXPECT_EQ(edit_distance("rtol", "rotl"), 1u);  // a transposition is one typo
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3u);
  EXPECT_EQ(edit_distance("", "abc"), 3u);
  EXPECT_EQ(edit_distance("abc", ""), 3u);
}

TEST(Names, NearestIsOnlyAPlausibleTypo) {
  const std::vector<std::string> command_fields = {"sim", "robot", "torque", "voltage", "at"};
  EXPECT_EQ(nearest_name("t", command_fields), "at");
  EXPECT_EQ(nearest_name("torqeu", command_fields), "torque");
  EXPECT_EQ(nearest_name("robots", command_fields), "robot");
  EXPECT_FALSE(nearest_name("colour", command_fields).has_value());
  EXPECT_FALSE(nearest_name("mass", {"m", "Iz", "L"}).has_value());
  // Letter case counts least: "jw" is "Jw", not "rw".
  EXPECT_EQ(nearest_name("jw", {"rw", "Jw"}), "Jw");
  EXPECT_EQ(nearest_name("A", {"v", "a"}), "a");
}

TEST(Names, UnknownNameMessagesSayHowToFixIt) {
  EXPECT_EQ(unknown_name_message("field", "t", {"sim", "robot", "torque", "voltage", "at"}),
            "unknown field 't' (did you mean 'at'? valid: at, robot, sim, torque, voltage)");
  EXPECT_EQ(unknown_name_message("preset", "moon", {"paper"}), "unknown preset 'moon' (valid: paper)");
}

}  // namespace
}  // namespace twomr::sim
