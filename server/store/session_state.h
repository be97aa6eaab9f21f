// A session's state and its one name table: the name is what the catalog stores, the API's
// JSON says and the viewer shows. The same states, in the same order, are the protocol's
// SessionStatus.State (proto/semap.proto: QUEUED = 1 ...); a test holds the two together and
// the viewer takes its names from the protocol.
#pragma once

#include <array>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

namespace semap::store {

enum class SessionState { Queued = 1, Running, Done, Failed, Interrupted };

inline constexpr std::array<std::pair<SessionState, const char*>, 5> kSessionStateNames{
    {{SessionState::Queued, "queued"},
     {SessionState::Running, "running"},
     {SessionState::Done, "done"},
     {SessionState::Failed, "failed"},
     {SessionState::Interrupted, "interrupted"}}};

inline const char* stateName(SessionState state) {
  for (const auto& [s, name] : kSessionStateNames)
    if (s == state) return name;
  throw std::logic_error("session state without a name");
}

// Throws std::invalid_argument for a name that is not a state.
inline SessionState sessionStateFromName(std::string_view name) {
  for (const auto& [s, n] : kSessionStateNames)
    if (name == n) return s;
  throw std::invalid_argument("unknown session state '" + std::string(name) + "'");
}

}  // namespace semap::store
