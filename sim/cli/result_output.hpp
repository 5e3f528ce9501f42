#pragma once
// Where each twomr-sim command puts its result text: the --out file, or standard output.
#include <optional>
#include <string>

namespace twomr::cli {

// Writes text to *out_path (created or truncated, bytes as given) or, without a path, to standard
// output. Returns false when the text could not be written whole; for a file it has then said so
// on standard error (a closed standard output has no one to tell). The caller exits with status 1.
bool write_result_text(const std::optional<std::string>& out_path, const std::string& text);

}  // namespace twomr::cli
