#pragma once
// Work that runs on the worker pool but on no simulation's strand (building a model, drawing):
// whatever it throws is answered through the one exception mapping (rpc_errors.hpp).
#include <utility>

#include <boost/asio/post.hpp>

#include "core.hpp"
#include "reply.hpp"
#include "twomr/server/rpc_errors.hpp"

namespace twomr::server {

template <class F>
void on_workers(ServerCore& core, const Reply& reply, F fn) {
  boost::asio::post(core.workers, [reply = Reply(reply), fn = std::move(fn)]() mutable {
    try {
      fn(reply);
    } catch (...) {
      reply.error(current_rpc_error());
    }
  });
}

}  // namespace twomr::server
