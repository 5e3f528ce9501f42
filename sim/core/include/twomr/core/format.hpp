#pragma once
// Numbers and names as error messages show them.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace twomr::sim {

// The shortest text that reads back as the same double: "0.1", "4000060", "1e-07", "-0"; "inf",
// "-inf" and "nan" for the values that have no decimal form. A user who wrote 0.1 reads 0.1 back,
// not 0.10000000000000001, and no digit that matters is lost.
std::string format_number(double value);

// The names sorted and joined with ", ": how a message lists the valid choices.
std::string list_names(std::vector<std::string> names);

// Optimal-string-alignment distance (insertions, deletions, substitutions and transpositions of
// neighbours, each 1): how far a typo is from what was meant.
std::size_t edit_distance(std::string_view a, std::string_view b);

// The name in `known` nearest to `word`, if it is near enough to be what was meant (a third of the
// longer word's letters, at least one, not counting letter case); ties go to the one that differs
// less in case, then to the first in `known`.
std::optional<std::string> nearest_name(std::string_view word, const std::vector<std::string>& known);

// "unknown <what> 'word' (did you mean 'x'? valid: a, b, x)", without the question when no name is
// near: the message says how to fix the mistake, not only that there is one.
std::string unknown_name_message(std::string_view what, std::string_view word, const std::vector<std::string>& known);

}  // namespace twomr::sim
