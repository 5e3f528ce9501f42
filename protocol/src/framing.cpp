#include "twomr/protocol/framing.hpp"

#include <algorithm>

namespace twomr::protocol {

LineSplitter::LineSplitter(std::size_t max_line_bytes) : max_line_bytes_(std::max<std::size_t>(max_line_bytes, 1)) {}

void LineSplitter::feed(std::string_view data, std::vector<Frame>& out) {
  while (!data.empty()) {
    const std::size_t newline = data.find('\n');
    const std::string_view segment = data.substr(0, newline);
    if (discarding_) {
      // Still inside an oversize line: drop bytes until its newline.
    } else if (partial_.size() + segment.size() > max_line_bytes_) {
      Frame frame;
      frame.kind = Frame::Kind::oversize;
      frame.size_bytes = partial_.size() + segment.size();
      out.push_back(std::move(frame));
      partial_.clear();
      partial_.shrink_to_fit();  // give the large buffer back now, not when the connection ends
      discarding_ = true;
    } else {
      partial_.append(segment);
    }
    if (newline == std::string_view::npos) return;
    if (discarding_) {
      discarding_ = false;
    } else {
      finish_line(out);
    }
    data.remove_prefix(newline + 1);
  }
}

void LineSplitter::finish_line(std::vector<Frame>& out) {
  if (!partial_.empty() && partial_.back() == '\r') partial_.pop_back();
  const bool blank = std::all_of(partial_.begin(), partial_.end(), [](char c) {
    return c == ' ' || c == '\t' || c == '\r';
  });
  if (!blank) {
    Frame frame;
    frame.kind = Frame::Kind::line;
    frame.size_bytes = partial_.size();
    frame.text = std::move(partial_);
    out.push_back(std::move(frame));
  }
  partial_ = std::string();
}

}  // namespace twomr::protocol
