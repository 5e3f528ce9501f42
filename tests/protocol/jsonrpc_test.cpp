#include "twomr/protocol/jsonrpc.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <string>

namespace twomr::protocol {
namespace {

// By value: the Message is usually a temporary.
Request only_request(const Message& m) {
  EXPECT_EQ(m.entries.size(), 1u);
  return std::get<Request>(m.entries.at(0));
}

EnvelopeError only_error(const Message& m) {
  EXPECT_EQ(m.entries.size(), 1u);
  return std::get<EnvelopeError>(m.entries.at(0));
}

TEST(ParseMessage, RequestWithEachIdTypeKeepsTheIdExactly) {
  for (const std::string id : {"1", "\"abc\"", "null", "2.5", "-7", "18446744073709551615"}) {
    const auto m = parse_message(R"({"jsonrpc":"2.0","id":)" + id + R"(,"method":"server.info"})");
    EXPECT_FALSE(m.batch);
    const auto r = only_request(m);
    ASSERT_TRUE(r.id.has_value()) << id;
    EXPECT_EQ(dump(*r.id), id);
    EXPECT_EQ(r.method, "server.info");
    EXPECT_TRUE(r.params.is_object());
    EXPECT_FALSE(r.is_notification());
  }
}

TEST(ParseMessage, MissingIdIsANotificationNullIdIsNot) {
  EXPECT_TRUE(only_request(parse_message(R"({"jsonrpc":"2.0","method":"sim.list"})")).is_notification());
  EXPECT_FALSE(only_request(parse_message(R"({"jsonrpc":"2.0","id":null,"method":"sim.list"})")).is_notification());
}

TEST(ParseMessage, InvalidJsonIsParseErrorWithNullId) {
  for (const std::string text : {"{", "{\"jsonrpc\":\"2.0\",", "nope", "{\"a\":NaN}", "{\"a\":Infinity}", "[1,]",
                                 "{\"a\":\"\xff\xfe\"}"}) {
    const auto e = only_error(parse_message(text));
    EXPECT_EQ(e.error.code(), ErrorCode::parse_error) << text;
    EXPECT_TRUE(e.id.is_null());
    // The answer serialises even when the message quotes invalid UTF-8 from the input.
    const auto answer = json::parse(serialize_error(e.id, e.error));
    EXPECT_EQ(answer.at("error").at("code"), -32700);
    EXPECT_TRUE(answer.at("id").is_null());
  }
}

TEST(ParseMessage, NumberBeyondDoubleRangeKeepsTheRequestAndMarksTheField) {
  const auto r = only_request(parse_message(R"({"jsonrpc":"2.0","id":4,"method":"sim.step","params":{"sim":"s","dt":1e400}})"));
  EXPECT_EQ(r.id->get<int>(), 4);
  EXPECT_TRUE(is_number_overflow(r.params.at("dt")));
  EXPECT_FALSE(is_number_overflow(r.params.at("sim")));
  // Negative overflow and long mantissas too; an underflow is just zero.
  const auto r2 = only_request(parse_message(
      "{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"m\",\"params\":{\"a\":-2E+999,\"b\":1" + std::string(400, '0') +
      ",\"c\":1e-400,\"d\":\"1e400\"}}"));
  EXPECT_TRUE(is_number_overflow(r2.params.at("a")));
  EXPECT_TRUE(is_number_overflow(r2.params.at("b")));
  EXPECT_EQ(r2.params.at("c").get<double>(), 0.0);
  EXPECT_EQ(r2.params.at("d"), "1e400");  // inside a string it is only text
}

TEST(ParseMessage, OverflowingIdMakesTheRequestInvalid) {
  const auto e = only_error(parse_message(R"({"jsonrpc":"2.0","id":1e999,"method":"sim.list"})"));
  EXPECT_EQ(e.error.code(), ErrorCode::invalid_request);
  EXPECT_TRUE(e.id.is_null());
}

TEST(ParseMessage, NonObjectRequestsAreInvalidRequests) {
  for (const std::string text : {"5", "\"sim.list\"", "null", "true", "[1]", "[[]]"}) {
    const auto m = parse_message(text);
    ASSERT_EQ(m.entries.size(), 1u) << text;
    const auto& e = std::get<EnvelopeError>(m.entries[0]);
    EXPECT_EQ(e.error.code(), ErrorCode::invalid_request) << text;
    EXPECT_TRUE(e.id.is_null());
  }
}

TEST(ParseMessage, EnvelopeErrorsNameTheMemberAndKeepAValidId) {
  struct Case {
    std::string text;
    std::string data;
    json id;
  };
  const Case cases[] = {
      {R"({"id":3,"method":"sim.list"})", "jsonrpc", 3},
      {R"({"jsonrpc":"1.0","id":3,"method":"sim.list"})", "jsonrpc", 3},
      {R"({"jsonrpc":2.0,"id":"x","method":"sim.list"})", "jsonrpc", "x"},
      {R"({"jsonrpc":"2.0","id":3})", "method", 3},
      {R"({"jsonrpc":"2.0","id":3,"method":7})", "method", 3},
      {R"({"jsonrpc":"2.0","id":3,"method":"sim.step","params":"dt"})", "params", 3},
      {R"({"jsonrpc":"2.0","id":true,"method":"sim.list"})", "id", nullptr},
      {R"({"jsonrpc":"2.0","id":{"a":1},"method":"sim.list"})", "id", nullptr},
      {R"({"jsonrpc":"2.0","method":1,"params":"bar"})", "method", nullptr},
  };
  for (const auto& c : cases) {
    const auto e = only_error(parse_message(c.text));
    EXPECT_EQ(e.error.code(), ErrorCode::invalid_request) << c.text;
    EXPECT_EQ(e.error.data(), c.data) << c.text;
    EXPECT_EQ(e.id, c.id) << c.text;
  }
}

TEST(ParseMessage, BatchesKeepOrderAndMixRequestsNotificationsAndErrors) {
  const auto m = parse_message(
      R"([{"jsonrpc":"2.0","id":1,"method":"a"},{"jsonrpc":"2.0","method":"b"},7,{"jsonrpc":"2.0","id":"z","method":"c","params":[1]}])");
  EXPECT_TRUE(m.batch);
  ASSERT_EQ(m.entries.size(), 4u);
  EXPECT_EQ(std::get<Request>(m.entries[0]).method, "a");
  EXPECT_TRUE(std::get<Request>(m.entries[1]).is_notification());
  EXPECT_EQ(std::get<EnvelopeError>(m.entries[2]).error.code(), ErrorCode::invalid_request);
  EXPECT_TRUE(std::get<Request>(m.entries[3]).params.is_array());
}

TEST(ParseMessage, EmptyBatchIsOneInvalidRequestNotAnArray) {
  const auto m = parse_message("[]");
  EXPECT_FALSE(m.batch);
  EXPECT_EQ(only_error(m).error.code(), ErrorCode::invalid_request);
}

TEST(ParseMessage, BatchSizeAndNestingAreBounded) {
  std::string batch = "[";
  for (int i = 0; i < 5; ++i) batch += std::string(i ? "," : "") + R"({"jsonrpc":"2.0","method":"x"})";
  batch += "]";
  EnvelopeLimits limits;
  limits.max_batch_size = 4;
  const auto too_many = only_error(parse_message(batch, limits));
  EXPECT_EQ(too_many.error.code(), ErrorCode::invalid_request);
  EXPECT_EQ(too_many.error.data(), "max_batch_size");

  // A million nested arrays would overflow the stack of any recursive walk; it never gets parsed.
  const std::string deep = R"({"jsonrpc":"2.0","id":1,"method":"x","params":{"a":)" + std::string(1000000, '[') +
                           std::string(1000000, ']') + "}}";
  const auto too_deep = only_error(parse_message(deep));
  EXPECT_EQ(too_deep.error.code(), ErrorCode::invalid_request);
  EXPECT_EQ(too_deep.error.data(), "max_depth");

  // Brackets inside strings (with escaped quotes) are not nesting.
  const std::string text = R"({"jsonrpc":"2.0","id":1,"method":"x","params":{"a":"\"[[[[[[[[[[[[[[[[[[[[[[[["}})";
  EnvelopeLimits shallow;
  shallow.max_depth = 3;
  EXPECT_EQ(only_request(parse_message(text, shallow)).params.at("a").get<std::string>().size(), 25u);
}

TEST(Serialize, ResultsErrorsNotificationsAndBatchesAreJsonRpc) {
  const auto result = json::parse(serialize_result(7, json{{"t", 0.5}}));
  EXPECT_EQ(result.at("jsonrpc"), "2.0");
  EXPECT_EQ(result.at("id"), 7);
  EXPECT_EQ(result.at("result").at("t"), 0.5);
  EXPECT_FALSE(result.contains("error"));

  const auto error = json::parse(serialize_error("q", invalid_params("dt", "must be > 0")));
  EXPECT_EQ(error.at("id"), "q");
  EXPECT_EQ(error.at("error").at("code"), -32602);
  EXPECT_EQ(error.at("error").at("data"), "dt");
  EXPECT_NE(error.at("error").at("message").get<std::string>().find("dt"), std::string::npos);
  EXPECT_FALSE(error.contains("result"));

  const auto bare = json::parse(serialize_error(nullptr, RpcError(ErrorCode::method_not_found, "no")));
  EXPECT_FALSE(bare.at("error").contains("data"));

  const auto note = json::parse(serialize_notification("sim.state", json{{"t", 1}}));
  EXPECT_EQ(note.at("method"), "sim.state");
  EXPECT_FALSE(note.contains("id"));

  const auto batch = json::parse(serialize_batch({serialize_result(1, 1), serialize_result(2, 2)}));
  ASSERT_TRUE(batch.is_array());
  EXPECT_EQ(batch[1].at("id"), 2);
  EXPECT_EQ(json::parse(serialize_batch({})), json::array());

  // Text from the outside may be invalid UTF-8; serialising it must not throw.
  EXPECT_NO_THROW(serialize_error(1, RpcError(ErrorCode::invalid_params, "bad \xff byte", "x")));
}

// The envelopes as dump() of their parts gives them: the reference for both the json and the text
// paths, which share one envelope writer (text::append_id for the id, not dump).
std::string dumped_answer(const json& id, const std::string& member, const std::string& body) {
  return "{\"jsonrpc\":\"2.0\",\"id\":" + dump(id) + ",\"" + member + "\":" + body + "}";
}

std::string dumped_notification(const std::string& method, const std::string& params) {
  return "{\"jsonrpc\":\"2.0\",\"method\":" + dump(json(method)) + ",\"params\":" + params + "}";
}

TEST(Serialize, ReadyTextGetsTheEnvelopeDumpingItsJsonWouldGive) {
  const json result = json{{"robots", json::array()}, {"t", 0.25}, {"x", {1.0, -0.0, nullptr}}};
  const std::string text = dump(result);
  for (const json& id : {json(0), json(7), json(-7), json(18446744073709551615u),
                         json(std::numeric_limits<std::int64_t>::min()), json(2.5), json(-0.0), json(1e-300),
                         json("abc"), json(""), json("q\"\\/\x01\x1f\x7f\t caf\xc3\xa9"), json("bad \xff \xc3"),
                         json(nullptr)}) {
    EXPECT_EQ(serialize_result_text(id, text), dumped_answer(id, "result", text)) << dump(id);
    EXPECT_EQ(serialize_result(id, result), dumped_answer(id, "result", text)) << dump(id);
    const std::string error = serialize_error(id, RpcError(ErrorCode::invalid_params, "bad", "x"));
    EXPECT_EQ(error.substr(0, error.find(",\"error\":")), "{\"jsonrpc\":\"2.0\",\"id\":" + dump(id)) << dump(id);
  }
  for (const std::string method : {"sim.state", "m\"\\\n\xc3\xa9", "bad \xff"}) {
    EXPECT_EQ(serialize_notification_text(method, text), dumped_notification(method, text)) << method;
    EXPECT_EQ(serialize_notification(method, result), dumped_notification(method, text)) << method;
  }
  // An id as parse_message keeps it: each kind of number and string it can hold.
  for (const std::string id :
       {"1", "\"abc\"", "null", "2.5", "-7", "18446744073709551615", "1e2", "\"\\u00e9\\u0001\""}) {
    const auto m = parse_message(R"({"jsonrpc":"2.0","id":)" + id + R"(,"method":"sim.state"})");
    const auto r = only_request(m);
    ASSERT_TRUE(r.id.has_value()) << id;
    EXPECT_EQ(serialize_result_text(*r.id, text), dumped_answer(*r.id, "result", text)) << id;
    EXPECT_EQ(serialize_result(*r.id, result), dumped_answer(*r.id, "result", text)) << id;
  }
}

}  // namespace
}  // namespace twomr::protocol
