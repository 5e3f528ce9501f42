#pragma once
// NDJSON framing: bytes in, complete lines out. A line longer than max_line_bytes is reported once,
// as soon as it is known to be too long, and then discarded up to and including its newline, so the
// memory held per connection never exceeds max_line_bytes and the next line parses normally.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace twomr::protocol {

struct Frame {
  enum class Kind { line, oversize };
  Kind kind = Kind::line;
  std::string text;           // the line without its "\n" (and without a trailing "\r"); empty for oversize
  std::size_t size_bytes = 0; // line: text.size(); oversize: bytes seen when it was found too long
};

class LineSplitter {
 public:
  explicit LineSplitter(std::size_t max_line_bytes);

  // Appends the frames completed by `data` to `out`. Lines holding only white space are skipped
  // (an empty line between messages is not an error).
  void feed(std::string_view data, std::vector<Frame>& out);

  std::size_t max_line_bytes() const { return max_line_bytes_; }
  // Bytes of the incomplete line held now (0 while discarding an oversize line).
  std::size_t buffered_bytes() const { return partial_.size(); }
  bool discarding() const { return discarding_; }

 private:
  void finish_line(std::vector<Frame>& out);

  std::size_t max_line_bytes_;
  std::string partial_;
  bool discarding_ = false;
};

}  // namespace twomr::protocol
