#include "twomr/protocol/framing.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace twomr::protocol {
namespace {

std::vector<Frame> feed_all(LineSplitter& splitter, const std::string& data, std::size_t chunk) {
  std::vector<Frame> out;
  for (std::size_t i = 0; i < data.size(); i += chunk) splitter.feed(std::string_view(data).substr(i, chunk), out);
  return out;
}

TEST(LineSplitter, SplitsLinesWhateverTheChunking) {
  const std::string data = "{\"a\":1}\n{\"b\":2}\r\n\n   \n{\"c\":3}\n{\"partial\"";
  for (std::size_t chunk : {1u, 2u, 3u, 7u, 1000u}) {
    LineSplitter splitter(1024);
    const auto frames = feed_all(splitter, data, chunk);
    ASSERT_EQ(frames.size(), 3u) << "chunk " << chunk;
    EXPECT_EQ(frames[0].text, "{\"a\":1}");
    EXPECT_EQ(frames[1].text, "{\"b\":2}");  // the \r of CRLF is dropped
    EXPECT_EQ(frames[2].text, "{\"c\":3}");
    for (const auto& f : frames) EXPECT_EQ(f.kind, Frame::Kind::line);
    EXPECT_EQ(splitter.buffered_bytes(), std::string("{\"partial\"").size());
  }
}

TEST(LineSplitter, LineOfExactlyTheLimitIsAccepted) {
  LineSplitter splitter(10);
  std::vector<Frame> out;
  splitter.feed(std::string(10, 'x') + "\n", out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].kind, Frame::Kind::line);
  EXPECT_EQ(out[0].text.size(), 10u);
}

TEST(LineSplitter, OversizeLineIsReportedOnceDiscardedAndTheNextLineSurvives) {
  for (std::size_t chunk : {1u, 5u, 64u, 100000u}) {
    LineSplitter splitter(10);
    const std::string data = std::string(11, 'x') + std::string(5000, 'y') + "\n{\"ok\":1}\n";
    const auto frames = feed_all(splitter, data, chunk);
    ASSERT_EQ(frames.size(), 2u) << "chunk " << chunk;
    EXPECT_EQ(frames[0].kind, Frame::Kind::oversize);
    EXPECT_GT(frames[0].size_bytes, 10u);
    EXPECT_EQ(frames[1].kind, Frame::Kind::line);
    EXPECT_EQ(frames[1].text, "{\"ok\":1}");
    EXPECT_FALSE(splitter.discarding());
  }
}

TEST(LineSplitter, OversizeIsReportedBeforeItsNewlineArrivesAndNothingIsHeld) {
  LineSplitter splitter(100);
  std::vector<Frame> out;
  for (int i = 0; i < 1000; ++i) {
    splitter.feed(std::string(1000, 'z'), out);
    EXPECT_LE(splitter.buffered_bytes(), 100u);
  }
  ASSERT_EQ(out.size(), 1u);  // one report for one line, however long it grows
  EXPECT_EQ(out[0].kind, Frame::Kind::oversize);
  EXPECT_TRUE(splitter.discarding());
  splitter.feed("tail\nnext\n", out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[1].text, "next");
}

TEST(LineSplitter, TwoOversizeLinesInARowAreTwoReports) {
  LineSplitter splitter(4);
  std::vector<Frame> out;
  splitter.feed("123456\n7890123\nab\n", out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].kind, Frame::Kind::oversize);
  EXPECT_EQ(out[1].kind, Frame::Kind::oversize);
  EXPECT_EQ(out[2].text, "ab");
}

}  // namespace
}  // namespace twomr::protocol
