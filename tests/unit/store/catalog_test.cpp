#include "store/catalog.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>

#include "semap.pb.h"
#include "support/temp_dir.h"

namespace semap::store {
namespace {

SessionRecord record(const std::string& id, const std::string& state, double created) {
  SessionRecord r;
  r.id = id;
  r.name = "clip " + id;
  r.state = sessionStateFromName(state);
  r.created_at = r.updated_at = created;
  r.job = {{"id", id}, {"crf", "final"}};
  r.progress = {{"frames_read", 10}};
  return r;
}

// The catalog's state names are the protocol's SessionStatus.State, in lower case and with the
// same numbers: the API's JSON and the stream say the same, and the viewer reads the protocol.
TEST(SessionState, NamesAndNumbersAreTheProtocols) {
  for (const auto& [state, name] : kSessionStateNames) {
    std::string proto_name = proto::SessionStatus::State_Name(
        static_cast<proto::SessionStatus::State>(static_cast<int>(state)));
    std::transform(proto_name.begin(), proto_name.end(), proto_name.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    EXPECT_EQ(proto_name, name);
    EXPECT_EQ(sessionStateFromName(name), state);
  }
  EXPECT_EQ(kSessionStateNames.size() + 1,
            static_cast<size_t>(proto::SessionStatus::State_ARRAYSIZE));
  EXPECT_THROW(sessionStateFromName("finished"), std::invalid_argument);
}

TEST(Catalog, KeepsSessionsAcrossReopening) {
  test::TempDir dir("catalog");
  {
    Catalog c(dir.path() / "semap.db");
    c.insert(record("b", "done", 2));
    c.insert(record("a", "running", 1));
    c.insert(record("c", "queued", 3));
    EXPECT_THROW(c.insert(record("a", "queued", 4)), std::runtime_error);
    SessionRecord b = *c.get("b");
    b.stats = {{"points", 1234}};
    b.error = "none";
    c.update(b);
  }
  Catalog c(dir.path() / "semap.db");
  const std::vector<SessionRecord> all = c.list();
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[0].id, "a");  // oldest first
  EXPECT_EQ(c.get("b")->stats["points"], 1234);
  EXPECT_EQ(c.get("b")->progress["frames_read"], 10);
  EXPECT_FALSE(c.get("zzz"));

  EXPECT_EQ(c.interruptRunning("server stopped"), std::vector<std::string>{"a"});
  EXPECT_EQ(c.get("a")->state, SessionState::Interrupted);
  EXPECT_EQ(c.get("a")->error, "server stopped");
  EXPECT_EQ(c.get("c")->state, SessionState::Queued);
  EXPECT_TRUE(c.remove("a"));
  EXPECT_FALSE(c.remove("a"));
  EXPECT_EQ(c.list().size(), 2u);
}

TEST(Catalog, SaysWhichFileItCannotOpen) {
  try {
    Catalog c("/nonexistent-dir/semap.db");
    FAIL() << "opened a catalog in a missing directory";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/semap.db"), std::string::npos);
  }
}

}  // namespace
}  // namespace semap::store
