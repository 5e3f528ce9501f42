// libFuzzer target: bytes as they arrive from a socket -> NDJSON frames -> JSON-RPC messages ->
// typed, validated params -> (for sim.create and scenario.run) the Simulation they describe.
// This is everything the server does with a request before any simulation work or I/O.
//
// Beyond "no crash, no sanitizer report", it checks the contracts the server relies on, and
// aborts (a finding) when one breaks:
//  1. Framing does not depend on how the bytes are split into reads: feeding the input at once and
//     in chunks gives the same frames; no frame is longer than the line limit.
//  2. parse_message never throws; its envelope errors are -32700, -32600 or -32601-free codes of
//     docs/protocol.md "Errors" with id null unless the member had a valid id.
//  3. A params parser throws nothing but RpcError, and that with -32602 or -32006 and data naming
//     the field or limit (a non-empty string).
//  4. Building a Simulation from validated params throws nothing but sim::InputError, naming a field.
//  5. Every answer the server could send serialises to valid JSON (even for invalid UTF-8 input).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <string_view>
#include <vector>

#include "twomr/protocol/bondgraph_requests.hpp"
#include "twomr/protocol/errors.hpp"
#include "twomr/protocol/framing.hpp"
#include "twomr/protocol/jsonrpc.hpp"
#include "twomr/protocol/requests.hpp"
#include "twomr/protocol/results.hpp"
#include "twomr/core/errors.hpp"
#include "twomr/scenario/simulation.hpp"

namespace {

using twomr::protocol::ErrorCode;
using twomr::protocol::Method;
using twomr::protocol::RpcError;
namespace tp = twomr::protocol;
namespace ts = twomr::sim;

// Small limits, so that inputs of libFuzzer's sizes reach the limit paths.
constexpr std::size_t kMaxLineBytes = 2048;
constexpr std::size_t kMaxRobotsToBuild = 8;
constexpr std::size_t kMaxElementsToBuild = 64;  // compiling is the same per element

[[noreturn]] void fail(const char* contract, const std::string& detail) {
  std::fprintf(stderr, "contract broken: %s: %s\n", contract, detail.c_str());
  std::abort();
}

void check_serialises(const std::string& text) {
  if (!nlohmann::json::accept(text)) fail("5 serialisation", "not valid JSON: " + text.substr(0, 200));
}

void check_params_error(const RpcError& e, const char* method) {
  const int code = static_cast<int>(e.code());
  if (code != static_cast<int>(ErrorCode::invalid_params) && code != static_cast<int>(ErrorCode::limit_exceeded)) {
    fail("3 params error code", std::string(method) + ": code " + std::to_string(code) + ": " + e.what());
  }
  if (!e.data().is_string() || e.data().get_ref<const std::string&>().empty()) {
    fail("3 params error names the field", std::string(method) + ": data " + tp::dump(e.data()) + ": " + e.what());
  }
}

// The part of the server's handlers that only validates: what each method does with its params
// before it touches a simulation.
void build_simulation(ts::SimulationConfig config) {
  if (config.robots.size() > kMaxRobotsToBuild) return;  // validation is the same per robot
  try {
    ts::Simulation simulation(std::move(config));
    (void)simulation.states();
  } catch (const ts::InputError& e) {
    if (e.field().empty()) fail("4 simulation error names the field", e.what());
  }
}

// bondgraph.simulate's worker compiles the graph and resolves the outputs before it runs.
void build_bond_graph_run(ts::BondGraphRunSpec spec) {
  if (spec.graph.elements().size() > kMaxElementsToBuild) return;
  try {
    ts::BondGraphRun run(std::move(spec));
    (void)run.sample_count();
  } catch (const ts::InputError& e) {
    if (e.field().empty()) fail("4 bond-graph error names the field", e.what());
  }
}

void validate(Method method, const nlohmann::json& params, const tp::RequestLimits& limits) {
  switch (method) {
    case Method::auth: (void)tp::parse_auth(params); break;
    case Method::server_info:
    case Method::model_presets:
    case Method::sim_list: tp::parse_no_params(params); break;
    case Method::model_describe: (void)tp::parse_model_describe(params); break;
    case Method::sim_create: {
      tp::SimCreateParams created = tp::parse_sim_create(params, limits);
      // From a snapshot, the server builds the simulation from its log's config, then replays.
      build_simulation(created.snapshot ? created.snapshot->log.config() : std::move(created.config));
      break;
    }
    case Method::sim_destroy:
    case Method::sim_pause:
    case Method::sim_snapshot: (void)tp::parse_sim_ref(params); break;
    case Method::sim_fork: (void)tp::parse_sim_fork(params); break;
    case Method::sim_command: (void)tp::parse_sim_command(params); break;
    case Method::sim_step: (void)tp::parse_sim_step(params, limits); break;
    case Method::sim_run: (void)tp::parse_sim_run(params); break;
    case Method::sim_state: (void)tp::parse_sim_state(params); break;
    case Method::sim_trajectory: (void)tp::parse_sim_trajectory(params); break;
    case Method::sim_render: (void)tp::parse_sim_render(params, limits); break;
    case Method::sim_subscribe: (void)tp::parse_sim_subscribe(params); break;
    case Method::sim_unsubscribe: (void)tp::parse_sim_unsubscribe(params); break;
    case Method::scenario_run: build_simulation(tp::parse_scenario_run(params, limits).scenario.config); break;
    case Method::bondgraph_simulate: build_bond_graph_run(tp::parse_bondgraph_simulate(params, limits).spec); break;
  }
}

void handle_line(const std::string& line) {
  const tp::Message message = tp::parse_message(line);
  tp::RequestLimits limits;
  std::vector<std::string> answers;
  for (const tp::Entry& entry : message.entries) {
    if (const auto* error = std::get_if<tp::EnvelopeError>(&entry)) {
      const int code = static_cast<int>(error->error.code());
      if (code != -32700 && code != -32600) fail("2 envelope error code", std::to_string(code));
      answers.push_back(tp::serialize_error(error->id, error->error));
      continue;
    }
    const tp::Request& request = std::get<tp::Request>(entry);
    const nlohmann::json id = request.id.value_or(nullptr);
    const auto method = tp::find_method(request.method);
    if (!method) {
      answers.push_back(tp::serialize_error(id, RpcError(ErrorCode::method_not_found, "no such method", request.method)));
      continue;
    }
    try {
      validate(*method, request.params, limits);
      // Echo the params back as a result: any text the client sent must serialise.
      answers.push_back(tp::serialize_result(id, request.params));
    } catch (const RpcError& e) {
      check_params_error(e, request.method.c_str());
      answers.push_back(tp::serialize_error(id, e));
    } catch (const std::exception& e) {
      fail("3 params parser throws only RpcError", request.method + ": " + e.what());
    }
  }
  for (const std::string& answer : answers) check_serialises(answer);
  if (message.batch && !answers.empty()) check_serialises(tp::serialize_batch(answers));
}

bool same_frames(const std::vector<tp::Frame>& a, const std::vector<tp::Frame>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].kind != b[i].kind || a[i].text != b[i].text) return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);

  std::vector<tp::Frame> at_once;
  tp::LineSplitter whole(kMaxLineBytes);
  whole.feed(bytes, at_once);

  // Chunk sizes taken from the input itself, so libFuzzer explores the splits too.
  std::vector<tp::Frame> chunked;
  tp::LineSplitter pieces(kMaxLineBytes);
  std::size_t offset = 0, k = 0;
  while (offset < size) {
    const std::size_t chunk = 1 + static_cast<std::uint8_t>(bytes[k++ % size]) % 97;
    pieces.feed(bytes.substr(offset, chunk), chunked);
    offset += chunk;
  }
  if (!same_frames(at_once, chunked)) fail("1 framing independent of reads", std::to_string(at_once.size()) + " vs " +
                                                                             std::to_string(chunked.size()) + " frames");
  if (whole.buffered_bytes() > kMaxLineBytes) fail("1 framing bounded", std::to_string(whole.buffered_bytes()));

  for (const tp::Frame& frame : at_once) {
    if (frame.kind == tp::Frame::Kind::oversize) {
      check_serialises(tp::serialize_error(nullptr, RpcError(ErrorCode::invalid_request, "line too long", "max_message_bytes")));
      continue;
    }
    if (frame.text.size() > kMaxLineBytes) fail("1 framing bounded", "frame of " + std::to_string(frame.text.size()));
    handle_line(frame.text);
  }
  return 0;
}
