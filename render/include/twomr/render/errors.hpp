#pragma once
// Errors of the renderer. Every error a caller can cause names the field at fault, so the server
// can answer with JSON-RPC data = field():
//   InvalidRequest -> -32602, LimitExceeded -> -32006, UnknownRobot -> -32002,
//   BackendError (OpenGL context, font, PNG library failures; not the caller's fault) -> -32603.
// Catch RenderError to get all of them; kind() tells them apart without a chain of catch blocks.

#include <stdexcept>
#include <string>

namespace twomr::render {

enum class RenderErrorKind { invalid_request, limit_exceeded, unknown_robot, backend };

class RenderError : public std::runtime_error {
 public:
  RenderError(RenderErrorKind kind, std::string field, const std::string& message)
      : std::runtime_error(message), kind_(kind), field_(std::move(field)) {}
  RenderErrorKind kind() const { return kind_; }
  // "width", "height", "window", "robots[2]", "tracks[1].x[17]", ... ("" for backend errors
  // that no input field caused).
  const std::string& field() const { return field_; }

 private:
  RenderErrorKind kind_;
  std::string field_;
};

// Out of range, non-finite, inverted or malformed input.
class InvalidRequest : public RenderError {
 public:
  InvalidRequest(std::string field, const std::string& message)
      : RenderError(RenderErrorKind::invalid_request, std::move(field), message) {}
};

// Valid but larger than RenderLimits allows (image width or height).
class LimitExceeded : public RenderError {
 public:
  LimitExceeded(std::string field, const std::string& message)
      : RenderError(RenderErrorKind::limit_exceeded, std::move(field), message) {}
};

// RenderRequest::robots names an id that has no track.
class UnknownRobot : public RenderError {
 public:
  UnknownRobot(std::string field, const std::string& message)
      : RenderError(RenderErrorKind::unknown_robot, std::move(field), message) {}
};

// The off-screen context, FreeType or libpng failed.
class BackendError : public RenderError {
 public:
  BackendError(std::string what_failed, const std::string& message)
      : RenderError(RenderErrorKind::backend, std::move(what_failed), message) {}
};

}  // namespace twomr::render
