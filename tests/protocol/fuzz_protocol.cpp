// libFuzzer target (TWOMR_FUZZ=ON, clang): any bytes through the framing, the envelope parser,
// every typed-params parser and the serialisers. The only exceptions allowed out of the typed
// parsers are RpcError; nothing may crash, hang or leak.
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <variant>
#include <vector>

#include "twomr/protocol/bondgraph_requests.hpp"
#include "twomr/protocol/framing.hpp"
#include "twomr/protocol/jsonrpc.hpp"
#include "twomr/protocol/requests.hpp"

using namespace twomr::protocol;

namespace {

template <class F>
void try_parse(F&& parse) {
  try {
    parse();
  } catch (const RpcError& e) {
    (void)serialize_error(1, e);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  LineSplitter splitter(256);
  std::vector<Frame> frames;
  splitter.feed(text, frames);

  RequestLimits limits;
  limits.max_step_s = 10;  // keep parsed scenarios small
  const Message message = parse_message(text);
  for (const Entry& entry : message.entries) {
    if (const auto* error = std::get_if<EnvelopeError>(&entry)) {
      (void)serialize_error(error->id, error->error);
      continue;
    }
    const auto& params = std::get<Request>(entry).params;
    try_parse([&] { parse_no_params(params); });
    try_parse([&] { parse_auth(params); });
    try_parse([&] { parse_model_describe(params); });
    try_parse([&] { parse_sim_create(params, limits); });
    try_parse([&] { parse_sim_ref(params); });
    try_parse([&] { parse_sim_command(params); });
    try_parse([&] { parse_sim_step(params, limits); });
    try_parse([&] { parse_sim_run(params); });
    try_parse([&] { parse_sim_state(params); });
    try_parse([&] { parse_sim_trajectory(params); });
    try_parse([&] { parse_sim_render(params, limits); });
    try_parse([&] { parse_sim_subscribe(params); });
    try_parse([&] { parse_sim_unsubscribe(params); });
    try_parse([&] { parse_scenario_run(params, limits); });
    try_parse([&] { parse_sim_fork(params); });
    try_parse([&] { parse_bondgraph_simulate(params, limits); });
    (void)serialize_result(std::get<Request>(entry).id.value_or(nullptr), params);
  }
  return 0;
}
