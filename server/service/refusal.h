// Why the service refused a request, in its own terms: a kind, a stable code and a message in
// words. net/ answers it with the HTTP status of its kind (net/api_routes.cpp).
#pragma once

#include <stdexcept>
#include <string>

namespace semap::service {

enum class RefusalKind {
  BadInput,    // the request's content: an unknown model, not a video, a calibration that does not
               // fit
  NotFound,    // no such session
  Conflict,    // the session is not in a state that allows it
  Busy,        // the queue is full or the server is stopping: try again later
  OutOfSpace,  // the disk quota cannot be kept
};

class Refusal : public std::runtime_error {
 public:
  Refusal(RefusalKind kind, std::string code, const std::string& message)
      : std::runtime_error(message), kind_(kind), code_(std::move(code)) {}
  RefusalKind kind() const { return kind_; }
  const std::string& code() const { return code_; }

 private:
  RefusalKind kind_;
  std::string code_;
};

}  // namespace semap::service
