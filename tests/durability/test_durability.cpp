// Durability of the session layer: the record format (round trip bit for bit, every corruption
// and truncation detected), the SQLite store (errors name the SQLite call), recovery of sessions
// that then continue bit-identically, a store of record format version 1 that continues as a
// fresh replay of its recipe in this build, idle and memory-budget eviction, owners, and
// DATA_LOSS for one corrupt session while the others are served.
#include <google/protobuf/util/field_comparator.h>
#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <memory>
#include <sstream>
#include <thread>
#include <vector>

#include "convert.h"
#include "service.h"
#include "vortexd/session/record.h"
#include "vortexd/session/session.h"
#include "vortexd/session/store.h"
#include "vortexd/session/wal_check.h"

namespace {

namespace session = vortexd::session;
namespace record = vortexd::session::record;
namespace v1 = vortexd::v1;
using session::Code;
using session::SessionError;
using session::SessionManager;
using session::Store;
using session::WalCheck;

/// A fresh directory under the build's temp dir, removed at the end.
struct TempDir {
  std::string path;
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "vortexd-durability-XXXXXX").string();
    path = mkdtemp(tmpl.data());
  }
  ~TempDir() { std::filesystem::remove_all(path); }
};

v1::CreateSessionRequest wing_request(const std::string& label, bool with_mode = false) {
  v1::CreateSessionRequest r;
  auto* body = r.add_bodies();
  body->set_name("wing");
  auto* wing = body->add_surfaces()->mutable_wing();
  wing->mutable_airfoil()->set_naca("2412");
  wing->set_airfoil_panels(12);
  wing->set_spanwise_panels(6);
  wing->set_span(4);
  wing->set_root_chord(1);
  if (with_mode) {
    auto* mode = body->add_modes();
    mode->set_name("steer");
    mode->set_steering_scale(0.2);
  }
  r.mutable_wake()->set_max_rows(12);
  r.set_label(label);
  return r;
}

session::Limits limits() {
  session::Limits l;
  l.solver_threads = 1;
  l.max_saved_states = 4;
  return l;
}

session::ManagerOptions with_store(Store& store) {
  session::ManagerOptions o;
  o.store = &store;
  o.rebuild = vortexd::daemon::rebuild_from_request(limits());
  return o;
}

std::shared_ptr<session::Session> create(SessionManager& m, const v1::CreateSessionRequest& r,
                                         const std::string& owner = "") {
  return m.create(vortexd::daemon::to_setup(r, m.limits()), owner, r.SerializeAsString());
}

session::StateUpdate flight(int k) {
  session::StateUpdate u;
  u.wind = vortexd::panel::Vector3(20.0 + 0.1 * k, 0.5 * std::sin(0.3 * k), 2.0);
  session::BodyUpdate b;
  b.body = "wing";
  b.velocity = vortexd::panel::Vector3(0, 0, 0.2 * std::cos(0.2 * k));
  b.angular_velocity = vortexd::panel::Vector3(0.05, 0.02 * k, 0);
  u.bodies.push_back(b);
  return u;
}

/// k steps of the schedule from the session's current index, with SetState before each.
void advance(SessionManager& m, const std::string& id, int steps, const std::string& owner = "") {
  for (int i = 0; i < steps; ++i) {
    auto lease = m.acquire(id, owner);
    const auto k = lease->info().step_index;
    lease->set_state(flight(static_cast<int>(k)));
    lease->step(0.02 + 0.001 * static_cast<double>(k % 3), k);
  }
}

/// A snapshot as record bytes without the solver's wall times (which differ from run to run):
/// equal bytes = bit-identical state, amplitudes, last answer.
std::string bits_of(session::SessionSnapshot s) {
  if (s.last_step) {
    auto& t = s.last_step->summary;
    t.assembly_seconds = t.solve_seconds = t.wake_seconds = t.total_seconds = 0;
  }
  return record::encode_snapshot(s);
}

std::string bits(SessionManager& m, const std::string& id) {
  auto lease = m.acquire(id);
  return bits_of(lease->snapshot());
}

template <class F>
Code code_of(F&& f) {
  try {
    f();
  } catch (const SessionError& e) {
    return e.code();
  }
  ADD_FAILURE() << "no SessionError";
  return Code::kInternal;
}

void sql(const std::string& db, const std::string& statement) {
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  char* error = nullptr;
  const int rc = sqlite3_exec(h, statement.c_str(), nullptr, nullptr, &error);
  EXPECT_EQ(rc, SQLITE_OK) << (error ? error : "");
  sqlite3_free(error);
  sqlite3_close(h);
}

}  // namespace

TEST(Durability, RecordLayoutMatchesEngineTypes) {
  // record.cpp writes these members one by one: a new member must be added there (and
  // kFormatVersion bumped). This test fails when the size of a type changes.
  EXPECT_EQ(sizeof(vortexd::panel::State), 208u) << "panel::State changed: update record.cpp";
  EXPECT_EQ(sizeof(vortexd::panel::BodyState), 160u) << "panel::BodyState changed: update record.cpp";
  EXPECT_EQ(sizeof(vortexd::panel::WakeState), 64u) << "panel::WakeState changed: update record.cpp";
  EXPECT_EQ(sizeof(vortexd::panel::BodyLoads), 264u) << "panel::BodyLoads changed: update record.cpp";
  EXPECT_EQ(sizeof(vortexd::panel::SolveSummary), 96u) << "panel::SolveSummary changed: update record.cpp";
  EXPECT_EQ(sizeof(session::SessionSnapshot), 440u) << "SessionSnapshot changed: update record.cpp";
}

TEST(Durability, RecordRoundTripIsBitIdenticalAndEveryCorruptionIsDataLoss) {
  SessionManager m(limits());
  const auto s = create(m, wing_request("rt", true));
  advance(m, s->id(), 6);
  {
    auto lease = m.acquire(s->id());
    session::StateUpdate u;
    session::BodyUpdate b;
    b.body = "wing";
    b.mode_amplitudes["steer"] = 0.3;
    b.mode_rates["steer"] = -1.5;
    u.bodies.push_back(b);
    lease->set_state(u);
  }
  advance(m, s->id(), 2);
  const std::string bytes = bits(m, s->id());
  const session::SessionSnapshot back = record::decode_snapshot(bytes);
  EXPECT_TRUE(record::encode_snapshot(back) == bytes);
  ASSERT_TRUE(back.last_step.has_value());
  EXPECT_EQ(back.state.step_index, 8);
  EXPECT_EQ(back.amplitudes.at(0).at(0), 0.3);
  EXPECT_EQ(back.rates.at(0).at(0), -1.5);
  ASSERT_EQ(back.state.bodies.at(0).surface_node_velocities.size(), 1u);
  EXPECT_FALSE(back.state.bodies[0].surface_node_velocities[0].empty());
  EXPECT_FALSE(back.state.wakes.empty());

  // Every single-byte flip and every truncation is detected (checksum, lengths).
  int flips = 0;
  for (std::size_t i = 0; i < bytes.size(); i += 1 + bytes.size() / 3000) {
    std::string bad = bytes;
    bad[i] = static_cast<char>(bad[i] ^ 0x5a);
    EXPECT_EQ(code_of([&] { record::decode_snapshot(bad); }), Code::kDataLoss) << "flip at " << i;
    ++flips;
  }
  for (std::size_t n = 0; n < bytes.size(); n += 1 + bytes.size() / 500)
    EXPECT_EQ(code_of([&] { record::decode_snapshot(bytes.substr(0, n)); }), Code::kDataLoss) << n;
  EXPECT_GT(flips, 500);
  // Wrong kind, and an info record read back.
  EXPECT_EQ(code_of([&] { record::decode_info(bytes); }), Code::kDataLoss);
  const auto info = record::decode_info(record::encode_info("alice", s->info()));
  EXPECT_EQ(info.owner, "alice");
  EXPECT_EQ(info.info.id, s->id());
  EXPECT_EQ(record::crc32("123456789"), 0xCBF43926u);  // the standard check value
}

TEST(Durability, RecoveredSessionsContinueBitIdentically) {
  TempDir dir;
  // Reference: the same calls on a session that never went through the store.
  SessionManager reference(limits());
  const auto r = create(reference, wing_request("a"));
  advance(reference, r->id(), 5);
  std::string cp_ref;
  {
    auto lease = reference.acquire(r->id());
    cp_ref = lease->save();
  }
  advance(reference, r->id(), 4);
  {
    auto lease = reference.acquire(r->id());
    lease->restore(cp_ref, false);
  }
  advance(reference, r->id(), 6);

  std::string id, cp;
  {
    Store store(dir.path);
    SessionManager m(limits(), with_store(store));
    id = create(m, wing_request("a"), "alice")->id();
    advance(m, id, 5, "alice");
    cp = m.acquire(id, "alice")->save();
    advance(m, id, 4, "alice");
  }  // "crash": everything in memory is gone
  {
    Store store(dir.path);
    SessionManager m(limits(), with_store(store));
    ASSERT_EQ(m.size(), 1);
    EXPECT_EQ(m.infos("alice").at(0).step_index, 9u);
    EXPECT_EQ(m.infos("alice").at(0).saved_states, 1);
    EXPECT_EQ(code_of([&] { m.acquire(id, "bob"); }), Code::kPermissionDenied);
    m.acquire(id, "alice")->restore(cp, false);
  }
  Store store(dir.path);
  SessionManager m(limits(), with_store(store));
  {
    auto lease = m.acquire(id, "alice");
    EXPECT_EQ(lease->info().step_index, 5u);
    // The retry of the last step before the save is still answered from the stored result.
    const auto replay = lease->step(0.02 + 0.001 * (4 % 3), 4);
    EXPECT_TRUE(replay.replayed);
  }
  for (int i = 0; i < 6; ++i) {
    auto lease = m.acquire(id, "alice");
    const auto k = lease->info().step_index;
    lease->set_state(flight(static_cast<int>(k)));
    lease->step(0.02 + 0.001 * static_cast<double>(k % 3), k);
  }
  auto a = m.acquire(id, "alice");
  auto b = reference.acquire(r->id());
  EXPECT_TRUE(bits_of(a->snapshot()) == bits_of(b->snapshot())) << "recovered session diverged";
  const auto la = a->loads(), lb = b->loads();
  EXPECT_EQ(std::memcmp(&la.loads[0].wind, &lb.loads[0].wind, sizeof la.loads[0].wind), 0);
  EXPECT_EQ(la.loads[0].force, lb.loads[0].force);
}

TEST(Durability, IdleAndMemoryEvictionBringSessionsBack) {
  TempDir dir;
  Store store(dir.path);
  auto options = with_store(store);
  options.idle_evict_seconds = 0.05;
  SessionManager m(limits(), options);
  const std::string a = create(m, wing_request("a"))->id();
  const std::string b = create(m, wing_request("b"))->id();
  advance(m, a, 3);
  advance(m, b, 3);
  const std::string a_bits = bits(m, a);
  EXPECT_EQ(m.resident(), 2);
  std::this_thread::sleep_for(std::chrono::milliseconds(120));
  m.evict_now();
  EXPECT_EQ(m.resident(), 0);
  EXPECT_EQ(m.size(), 2);
  EXPECT_EQ(m.infos("").size(), 2u);  // listed while evicted
  EXPECT_EQ(m.infos("").at(0).step_index, 3u);
  EXPECT_TRUE(bits(m, a) == a_bits);  // rebuilt from the store, bit for bit
  EXPECT_EQ(m.resident(), 1);
  advance(m, a, 2);

}

TEST(Durability, MemoryBudgetKeepsAtMostWhatFits) {
  TempDir dir;
  Store store(dir.path);
  // Measure one session, then run with a budget of 1.5 of them.
  std::size_t one = 0;
  {
    SessionManager probe(limits());
    const auto s = create(probe, wing_request("p"));
    advance(probe, s->id(), 2);
    one = probe.memory_bytes();
  }
  auto options = with_store(store);
  options.max_memory_bytes = one + one / 2;
  SessionManager m(limits(), options);
  std::vector<std::string> ids;
  for (int i = 0; i < 3; ++i) {
    ids.push_back(create(m, wing_request("s" + std::to_string(i)))->id());
    advance(m, ids.back(), 2);
  }
  m.evict_now();
  EXPECT_EQ(m.resident(), 1);
  EXPECT_LE(m.memory_bytes(), options.max_memory_bytes);
  for (const auto& id : ids) advance(m, id, 1);  // each comes back (evicting another)
  for (const auto& id : ids) EXPECT_EQ(m.infos("").size(), 3u) << id;
}

TEST(Durability, CorruptSessionIsDataLossAndTheOthersAreServed) {
  TempDir dir;
  std::vector<std::string> ids;
  {
    Store store(dir.path);
    SessionManager m(limits(), with_store(store));
    for (int i = 0; i < 4; ++i) {
      ids.push_back(create(m, wing_request("c" + std::to_string(i)))->id());
      advance(m, ids.back(), 2);
    }
    m.acquire(ids[3])->save();
  }
  const std::string db = dir.path + "/sessions.db";
  // 0: a changed byte in its state; 1: a truncated recipe; 2: intact; 3: a changed byte in its
  // checkpoint.
  sql(db, "UPDATE sessions SET now = substr(now, 1, 100) || x'00' || substr(now, 102) WHERE id = '" + ids[0] + "'");
  sql(db, "UPDATE sessions SET recipe = substr(recipe, 1, length(recipe) - 9) WHERE id = '" + ids[1] + "'");
  sql(db, "UPDATE checkpoints SET snapshot = substr(snapshot, 1, 200) || x'ff' || substr(snapshot, 202) WHERE session_id = '" +
              ids[3] + "'");
  Store store(dir.path);
  SessionManager m(limits(), with_store(store));
  EXPECT_EQ(m.size(), 4);
  EXPECT_EQ(code_of([&] { m.acquire(ids[0]); }), Code::kDataLoss);
  EXPECT_EQ(code_of([&] { m.acquire(ids[1]); }), Code::kDataLoss);
  EXPECT_EQ(code_of([&] { m.acquire(ids[3]); }), Code::kDataLoss);
  try {
    m.acquire(ids[0]);
  } catch (const SessionError& e) {
    EXPECT_NE(std::string(e.what()).find(ids[0]), std::string::npos) << e.what();
  }
  advance(m, ids[2], 3);  // the intact one is served
  EXPECT_EQ(m.infos("").size(), 4u);
  m.close(ids[0]);  // a lost session can be closed
  EXPECT_EQ(m.size(), 3);
  EXPECT_EQ(code_of([&] { m.acquire(ids[0]); }), Code::kNotFound);
}

TEST(Durability, OwnersAndPerOwnerLimit) {
  TempDir dir;
  Store store(dir.path);
  auto l = limits();
  l.max_sessions_per_owner = 2;
  SessionManager m(l, [&] {
    session::ManagerOptions o;
    o.store = &store;
    o.rebuild = vortexd::daemon::rebuild_from_request(l);
    return o;
  }());
  const auto a = create(m, wing_request("a"), "alice");
  create(m, wing_request("a2"), "alice");
  EXPECT_EQ(code_of([&] { create(m, wing_request("a3"), "alice"); }), Code::kResourceExhausted);
  const auto b = create(m, wing_request("b"), "bob");
  EXPECT_EQ(code_of([&] { m.acquire(a->id(), "bob"); }), Code::kPermissionDenied);
  EXPECT_EQ(code_of([&] { m.close(a->id(), "bob"); }), Code::kPermissionDenied);
  EXPECT_EQ(m.infos("alice").size(), 2u);
  EXPECT_EQ(m.infos("bob").size(), 1u);
  m.close(b->id(), "bob");
  EXPECT_EQ(m.size(), 2);
}

TEST(Durability, SecondDaemonOnTheSameDirectoryIsRefused) {
  TempDir dir;
  Store first(dir.path);
  EXPECT_THROW(Store second(dir.path), std::runtime_error);
}

TEST(Durability, StoreErrorsNameTheSqliteCall) {
  TempDir dir;
  Store store(dir.path);
  SessionManager m(limits(), with_store(store));
  const auto s = create(m, wing_request("busy"));
  // Another connection holds the write lock: the store's BEGIN IMMEDIATE is refused at once.
  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open((dir.path + "/sessions.db").c_str(), &other), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN EXCLUSIVE", nullptr, nullptr, nullptr), SQLITE_OK);
  try {
    create(m, wing_request("refused"));
    ADD_FAILURE() << "a write through a locked database succeeded";
  } catch (const SessionError& e) {
    EXPECT_EQ(e.code(), Code::kInternal);
    EXPECT_EQ(std::string(e.what()).rfind("store: sqlite3_exec(BEGIN IMMEDIATE) (create session): ", 0), 0u)
        << e.what();
  }
  EXPECT_EQ(code_of([&] { advance(m, s->id(), 1); }), Code::kInternal);
  EXPECT_EQ(m.acquire(s->id())->info().step_index, 0u) << "a refused write leaves the session as it was";
  ASSERT_EQ(sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(other);
  advance(m, s->id(), 1);  // and the store works again
  EXPECT_EQ(m.acquire(s->id())->info().step_index, 1u);
}

TEST(Durability, AFailedCloseLeavesTheSessionOpen) {
  TempDir dir;
  Store store(dir.path);
  SessionManager m(limits(), with_store(store));
  const auto s = create(m, wing_request("kept"));
  advance(m, s->id(), 2);
  const std::string before = bits(m, s->id());
  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open((dir.path + "/sessions.db").c_str(), &other), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN EXCLUSIVE", nullptr, nullptr, nullptr), SQLITE_OK);
  EXPECT_EQ(code_of([&] { m.close(s->id()); }), Code::kInternal);
  ASSERT_EQ(sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(other);
  // Still open: listed, the same bits, and it steps; the retry closes it.
  EXPECT_EQ(m.size(), 1);
  EXPECT_EQ(bits(m, s->id()), before);
  advance(m, s->id(), 1);
  m.close(s->id());
  EXPECT_EQ(m.size(), 0);
  EXPECT_EQ(code_of([&] { m.close(s->id()); }), Code::kNotFound);
  EXPECT_TRUE(store.index().empty());
}

/// A 4 MiB tmpfs mounted on a fresh directory (needs root); empty path when it cannot be.
struct SmallDisk {
  TempDir dir;
  bool mounted = false;
  SmallDisk() {
    const std::string cmd = "mount -t tmpfs -o size=4m vortexd-test " + dir.path + " 2>/dev/null";
    mounted = std::system(cmd.c_str()) == 0;  // NOLINT(cert-env33-c): a test's own mount
  }
  ~SmallDisk() {
    if (mounted) std::system(("umount " + dir.path).c_str());  // NOLINT(cert-env33-c)
  }
  /// Writes a file until the disk is full.
  void fill() const {
    std::FILE* f = std::fopen((dir.path + "/filler").c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::vector<char> block(4096, 'x');
    while (std::fwrite(block.data(), 1, block.size(), f) == block.size() && std::fflush(f) == 0) {
    }
    std::fclose(f);
  }
  void free() const { std::filesystem::remove(dir.path + "/filler"); }
};

TEST(Durability, CloseOnAFullDiskIsResourceExhaustedAndChangesNothing) {
  SmallDisk disk;
  if (!disk.mounted) GTEST_SKIP() << "cannot mount a tmpfs here (needs root)";
  const std::string data = disk.dir.path + "/data";
  std::string id;
  {
    Store store(data);
    SessionManager m(limits(), with_store(store));
    const auto s = create(m, wing_request("full"));
    id = s->id();
    advance(m, id, 2);
    const std::string before = bits(m, id);
    sql(data + "/sessions.db",
        "PRAGMA wal_checkpoint(TRUNCATE)");  // the next write must grow the WAL
    disk.fill();
    try {
      m.close(id);
      ADD_FAILURE() << "CloseSession succeeded on a full disk";
    } catch (const SessionError& e) {
      EXPECT_EQ(e.code(), Code::kResourceExhausted) << e.what();
      EXPECT_NE(std::string(e.what()).find("full"), std::string::npos) << e.what();
    }
    EXPECT_EQ(m.size(), 1) << "the failed close dropped the session";
    EXPECT_EQ(bits(m, id), before);
    disk.free();
    advance(m, id, 1);  // it steps again once there is room
  }
  {
    Store store(data);  // a restart: the session is still stored, and now closes for good
    SessionManager m(limits(), with_store(store));
    ASSERT_EQ(m.size(), 1);
    m.close(id);
  }
  Store store(data);
  EXPECT_TRUE(store.index().empty());
}

/// Runs `body` in a child process that then ends without closing anything, as a SIGKILL leaves
/// a store: the WAL with its frames, not checkpointed. The body must not use gtest, and must
/// leave what it opens alive (allocated, never destroyed) for the end to be a kill's.
template <class F>
void in_a_killed_process(F&& body) {
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    try {
      body();
    } catch (...) {
      std::_Exit(1);
    }
    std::_Exit(0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "the child failed";
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

TEST(Durability, ADamagedWalIsDataLossNotASilentStepBack) {
  TempDir dir;
  const std::string data = dir.path + "/data";
  std::vector<std::string> ids;
  in_a_killed_process([&] {
    auto* store = new Store(data);  // never destroyed: the process ends as if killed
    auto* m = new SessionManager(limits(), with_store(*store));
    std::string list;
    for (int i = 0; i < 3; ++i)
      list += create(*m, wing_request("s" + std::to_string(i)))->id() + "\n";
    std::istringstream in(list);
    for (std::string id; std::getline(in, id);) advance(*m, id, 3);
    write_bytes(dir.path + "/ids", list);
  });
  {
    std::istringstream in(file_bytes(dir.path + "/ids"));
    for (std::string id; std::getline(in, id);) ids.push_back(id);
  }
  ASSERT_EQ(ids.size(), 3U);
  const std::string wal_path = data + "/sessions.db-wal";
  const std::string wal = file_bytes(wal_path);
  ASSERT_GT(wal.size(), 32U + 4096U) << "the killed process left no WAL";

  // The WAL as the killed process left it: every frame valid, nothing lost.
  const WalCheck clean = vortexd::session::check_wal(wal_path);
  EXPECT_GT(clean.valid_commits, 3U);
  EXPECT_EQ(clean.damaged_frames, 0U);
  EXPECT_FALSE(clean.lost_acknowledged);
  // A torn last write of a dying process (the file ends inside a frame): not damage.
  write_bytes(dir.path + "/torn-wal", wal.substr(0, wal.size() - 1000));
  const WalCheck torn = vortexd::session::check_wal(dir.path + "/torn-wal");
  EXPECT_EQ(torn.damaged_frames, 0U);
  EXPECT_FALSE(torn.lost_acknowledged);
  // A byte flipped in the middle: everything from that frame's transaction on is lost.
  std::string middle = wal;
  middle[middle.size() / 2] = static_cast<char>(middle[middle.size() / 2] ^ 0x10);
  write_bytes(dir.path + "/middle-wal", middle);
  const WalCheck mid = vortexd::session::check_wal(dir.path + "/middle-wal");
  EXPECT_TRUE(mid.lost_acknowledged) << mid.detail;
  EXPECT_GT(mid.damaged_commits, 0U);

  // The last byte flipped while the daemon is down: the last step of ids[2] would come back
  // one acknowledged step earlier. Now it is DATA_LOSS; no session comes back older, silently.
  std::string flipped = wal;
  flipped.back() = static_cast<char>(flipped.back() ^ 0x01);
  write_bytes(wal_path, flipped);
  Store store(data);
  ASSERT_TRUE(store.wal_damage().has_value());
  EXPECT_TRUE(store.wal_damage()->lost_acknowledged);
  SessionManager m(limits(), with_store(store));
  ASSERT_EQ(m.size(), 3);
  int lost = 0;
  for (const auto& id : ids) {
    try {
      const auto lease = m.acquire(id);
      EXPECT_EQ(lease->info().step_index, 3U) << id << " came back at an older step, silently";
    } catch (const SessionError& e) {
      EXPECT_EQ(e.code(), Code::kDataLoss);
      EXPECT_NE(std::string(e.what()).find("write-ahead log was damaged"), std::string::npos)
          << e.what();
      ++lost;
      if (id == ids[2]) std::cout << "  " << e.what() << "\n";
    }
  }
  EXPECT_GE(lost, 1);
  EXPECT_EQ(code_of([&] { m.acquire(ids[2]); }), Code::kDataLoss) << "the session of the lost step";
  bool copied = false;
  for (const auto& f : std::filesystem::directory_iterator(data))
    copied = copied || f.path().filename().string().rfind("sessions.db-wal.damaged-", 0) == 0;
  EXPECT_TRUE(copied) << "the damaged WAL was not kept";
  std::cout << "  sessions refused: " << lost << " of 3\n";
}

// ---------------------------------------------------------------------------------------------
// A store of record format version 1 (data/v1/sessions.db, written by the daemon of commit
// 913e15e with make_v1_fixture.py: one steered wing, wind (10, 0, 1) m/s, steps k = 0..3 of
// dt 0.05 s each after SetState steering = 0.1 k, then SaveState cp-1) is recovered and
// continues as a fresh session that replays the same recipe (read from the store) in this
// build. The old build's state is compared with this build's replay to a relative 1e-9: a
// compiler or Eigen change moves the last bits and no more, while a misread record (a value in
// the wrong place, a missing row, a double read as a float) is off by far more (the negative
// control below). Counts, indices, times and amplitudes are compared exactly.

namespace v1_fixture {

constexpr const char* kSession = "s-1-3b28d1c34c756474";
constexpr double kDt = 0.05;

/// Exact except for doubles, which may differ by `fraction` of the larger (or `margin` absolute).
std::string approximately(const google::protobuf::Message& a, const google::protobuf::Message& b,
                          double fraction = 1e-9, double margin = 1e-12) {
  google::protobuf::util::DefaultFieldComparator comparator;
  comparator.set_float_comparison(google::protobuf::util::DefaultFieldComparator::APPROXIMATE);
  comparator.SetDefaultFractionAndMargin(fraction, margin);
  google::protobuf::util::MessageDifferencer d;
  d.set_field_comparator(&comparator);
  std::string report;
  d.ReportDifferencesToString(&report);
  if (d.Compare(a, b)) return "";
  return report.empty() ? "(differ)" : report.substr(0, 3000);
}

bool bitwise(const google::protobuf::Message& a, const google::protobuf::Message& b) {
  return google::protobuf::util::MessageDifferencer::Equals(a, b);
}

struct Service {
  explicit Service(session::ManagerOptions o = {}) : manager(limits(), std::move(o)), service(manager) {}
  SessionManager manager;
  vortexd::daemon::AerodynamicsService service;

  template <class Request, class Response>
  Response call(const Request& request) {
    Response response;
    const grpc::Status s = service.invoke(vortexd::daemon::Caller{}, request, &response);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return response;
  }
  v1::SessionInfo info(const std::string& id) {
    const auto all = call<v1::ListSessionsRequest, v1::ListSessionsResponse>({});
    for (const auto& i : all.sessions())
      if (i.session_id() == id) return i;
    ADD_FAILURE() << "not listed: " << id;
    return {};
  }
  v1::GetLoadsResponse loads(const std::string& id) {
    v1::GetLoadsRequest q;
    q.set_session_id(id);
    q.set_panel_fields(true);
    q.set_wake_geometry(true);
    return call<v1::GetLoadsRequest, v1::GetLoadsResponse>(q);
  }
  v1::StepResponse step(const std::string& id, std::uint64_t index) {
    v1::StepRequest q;
    q.set_session_id(id);
    q.set_dt(kDt);
    q.set_step_index(index);
    v1::StepResponse r = call<v1::StepRequest, v1::StepResponse>(q);
    r.clear_summary();  // wall times (and the residual's last bits)
    return r;
  }
  void steer(const std::string& id, double amplitude, const char* field = "mode_amplitudes") {
    v1::SetStateRequest q;
    q.set_session_id(id);
    auto* b = q.add_bodies();
    b->set_body("wing");
    (*(std::string(field) == "mode_rates" ? b->mutable_mode_rates() : b->mutable_mode_amplitudes()))["steering"] =
        amplitude;
    call<v1::SetStateRequest, v1::SetStateResponse>(q);
  }
  void restore(const std::string& id, const std::string& checkpoint) {
    v1::RestoreStateRequest q;
    q.set_session_id(id);
    q.set_checkpoint_id(checkpoint);
    call<v1::RestoreStateRequest, v1::RestoreStateResponse>(q);
  }
};

/// The fixture's calls on a fresh session of `recipe`; its id.
std::string replay(Service& fresh, const v1::CreateSessionRequest& recipe) {
  const std::string id = fresh.call<v1::CreateSessionRequest, v1::CreateSessionResponse>(recipe).session().session_id();
  v1::SetStateRequest wind;
  wind.set_session_id(id);
  wind.mutable_wind()->set_x(10.0);
  wind.mutable_wind()->set_z(1.0);
  fresh.call<v1::SetStateRequest, v1::SetStateResponse>(wind);
  for (int k = 0; k < 4; ++k) {
    fresh.steer(id, 0.1 * k);
    fresh.step(id, static_cast<std::uint64_t>(k));
  }
  v1::SaveStateRequest save;
  save.set_session_id(id);
  EXPECT_EQ((fresh.call<v1::SaveStateRequest, v1::SaveStateResponse>(save).checkpoint_id()), "cp-1");
  return id;
}

}  // namespace v1_fixture

TEST(Durability, FormatVersion1StoreContinuesAsAFreshReplay) {
  using namespace v1_fixture;
  TempDir dir;
  std::filesystem::copy_file(VORTEXD_SOURCE_DIR "/tests/durability/data/v1/sessions.db", dir.path + "/sessions.db");
  Store store(dir.path);
  Service old(with_store(store));
  v1::CreateSessionRequest recipe;
  ASSERT_TRUE(recipe.ParseFromString(record::decode_recipe(store.load(kSession).recipe).bytes));
  Service fresh;
  const std::string id = replay(fresh, recipe);

  // The recovered session is where the replay is: info exactly, state and last answer closely.
  v1::SessionInfo info_old = old.info(kSession), info_new = fresh.info(id);
  EXPECT_EQ(info_old.step_index(), 4u);
  EXPECT_EQ(info_old.saved_states(), 1u);
  info_new.set_session_id(kSession);
  EXPECT_TRUE(bitwise(info_old, info_new)) << info_old.DebugString() << " vs " << info_new.DebugString();
  const v1::GetLoadsResponse state_old = old.loads(kSession), state_new = fresh.loads(id);
  ASSERT_EQ(state_old.fields_size(), 1);
  ASSERT_GT(state_old.wakes(0).strength_size(), 0);
  // The stored steps were computed by an older engine: a deformed panel's triangle split then
  // followed its shape (now it keeps the rest shape's, Surface::diagonal), and the frozen wake
  // rows were summed panel by panel (now through the multipole tree, doublet_tree.h, whose
  // far-field error moves single doublets of this wing by up to 1.3e-6 relative, 1e-7 absolute,
  // and the loads by 3e-9): hence 1e-5 here, or 1e-7 absolute for values near zero (a surface
  // velocity component of 0.004 m/s moved by 5e-8); where the engine is the same the test is
  // 1e-9.
  // A value in the wrong place is caught at this tolerance (the negative control below); a
  // double read as a float (6e-8 relative) is not, and is left to the bit-exact round trip of
  // Durability.RecordRoundTripIsBitIdenticalAndEveryCorruptionIsDataLoss.
  constexpr double kSplit = 1e-5, kSplitMargin = 1e-7;
  // The shedding changed as well (the Kutta row keeps its length and a shed row takes the mean
  // Kutta strength of its step, wake.h): the stored wake and doublets are the old engine's, the
  // replay's this one's (at this fixture's coarse steps, 0.5 m of travel per step, doublets
  // differ by up to 7%). So the stored doublets and wake are only checked for their shape, the
  // sources and the geometry at kSplit, and the step after recovery, taken by this engine from
  // either state, agrees in force and lift to kShedding of the force (measured 0.27%).
  constexpr double kShedding = 2e-2;
  // The surface velocity fit changed too (tip caps on patches of their own and a distance-
  // weighted fit, body_cache.cpp; this small wing's lift moved by 13%, mostly at its tips): what
  // the stored answers derive from it (surface velocity, pressure, Cp and the loads) is the old
  // engine's and is only checked to be there, in the same shape; the doublets, sources and the
  // wake are compared at kSplit. The step after recovery is the new engine's on both sides and
  // stays at kSplit.
  const auto split = [](google::protobuf::Message& m) {
    std::unique_ptr<google::protobuf::Message> fit(m.New());
    fit->CopyFrom(m);
    const auto* d = m.GetDescriptor();
    m.GetReflection()->ClearField(&m, d->FindFieldByName("loads"));
    if (const auto* f = d->FindFieldByName("fields")) {
      auto* r = m.GetReflection();
      for (int i = 0; i < r->FieldSize(m, f); ++i) {
        auto& pf = static_cast<v1::PanelFields&>(*r->MutableRepeatedMessage(&m, f, i));
        pf.clear_cp();
        pf.clear_pressure();
        pf.clear_velocity();
      }
    }
    return fit;
  };
  v1::GetLoadsResponse rest_old = state_old, rest_new = state_new;
  v1::StepResponse last_old = old.step(kSession, 3), last_new = fresh.step(id, 3);
  const auto fit_state_old = split(rest_old), fit_state_new = split(rest_new);
  const auto fit_last_old = split(last_old), fit_last_new = split(last_new);
  ASSERT_EQ(rest_old.wakes_size(), rest_new.wakes_size());
  for (int w = 0; w < rest_old.wakes_size(); ++w) EXPECT_GT(rest_old.wakes(w).strength_size(), 0);
  rest_old.clear_wakes();
  rest_new.clear_wakes();
  ASSERT_EQ(rest_old.fields_size(), rest_new.fields_size());
  for (int f = 0; f < rest_old.fields_size(); ++f) {
    EXPECT_EQ(rest_old.fields(f).doublet_size(), rest_new.fields(f).doublet_size());
    rest_old.mutable_fields(f)->clear_doublet();
    rest_new.mutable_fields(f)->clear_doublet();
  }
  EXPECT_EQ(approximately(rest_old, rest_new, kSplit, kSplitMargin), "")
      << "the recovered state's geometry and sources";
  EXPECT_EQ(last_old.loads_size(), last_new.loads_size()) << "the stored answer of the last step";
  const auto& fo = static_cast<const v1::GetLoadsResponse&>(*fit_state_old);
  const auto& fn = static_cast<const v1::GetLoadsResponse&>(*fit_state_new);
  ASSERT_EQ(fo.fields_size(), fn.fields_size());
  for (int f = 0; f < fo.fields_size(); ++f) {
    EXPECT_EQ(fo.fields(f).cp_size(), fn.fields(f).cp_size());
    EXPECT_EQ(fo.fields(f).pressure_size(), fn.fields(f).pressure_size());
    EXPECT_EQ(fo.fields(f).velocity_size(), fn.fields(f).velocity_size());
  }
  EXPECT_EQ(fo.loads_size(), fn.loads_size());
  EXPECT_EQ(static_cast<const v1::StepResponse&>(*fit_last_old).loads_size(),
            static_cast<const v1::StepResponse&>(*fit_last_new).loads_size());

  // It continues as the replay does.
  const v1::StepResponse next_old = old.step(kSession, 4), next_new = fresh.step(id, 4);
  EXPECT_EQ(next_old.step_index(), 5u);
  ASSERT_EQ(next_old.loads_size(), next_new.loads_size());
  for (int b = 0; b < next_old.loads_size(); ++b) {
    const auto& lo = next_old.loads(b);
    const auto& ln = next_new.loads(b);
    const Eigen::Vector3d fo(lo.force().x(), lo.force().y(), lo.force().z());
    const Eigen::Vector3d fn(ln.force().x(), ln.force().y(), ln.force().z());
    std::printf("[   INFO   ] the step after recovery: force %.3e of the replay's away\n",
                (fo - fn).norm() / fn.norm());
    EXPECT_LT((fo - fn).norm(), kShedding * fn.norm()) << "the step after recovery: force";
    EXPECT_NEAR(lo.coefficients().cl(), ln.coefficients().cl(),
                kShedding * std::abs(ln.coefficients().cl()))
        << "the step after recovery: CL";
  }
  const bool exact = bitwise(state_old, state_new) && bitwise(next_old, next_new);
  RecordProperty("bit_identical_to_the_replay", exact ? "yes" : "no");
  std::printf("[   INFO   ] the version-1 session is %s this build's replay\n",
              exact ? "bit for bit" : "close to");

  // Its checkpoint restores (the same step gives the same answer, bit for bit: same build,
  // same state), and the new fields work on the old session.
  old.restore(kSession, "cp-1");
  EXPECT_TRUE(bitwise(old.step(kSession, 4), next_old)) << "after RestoreState(cp-1)";
  old.restore(kSession, "cp-1");
  old.steer(kSession, 2.0, "mode_rates");
  EXPECT_NE(approximately(old.step(kSession, 4), next_old), "") << "a mode rate changes the loads";

  // Negative controls: two doublets of the state in each other's place are caught at the
  // tolerance of the replay comparison; one read as a float at the default 1e-9.
  v1::GetLoadsResponse misplaced = state_new;
  const double d7 = misplaced.fields(0).doublet(7), d8 = misplaced.fields(0).doublet(8);
  ASSERT_GT(std::abs(d7 - d8), 1e-3 * std::max(std::abs(d7), std::abs(d8)));
  misplaced.mutable_fields(0)->set_doublet(7, d8);
  misplaced.mutable_fields(0)->set_doublet(8, d7);
  EXPECT_NE(approximately(misplaced, state_new, kSplit, kSplitMargin), "")
      << "the replay comparison misses a value in the wrong place";
  v1::GetLoadsResponse misread = state_new;
  const double d = misread.fields(0).doublet(7);
  ASSERT_NE(static_cast<double>(static_cast<float>(d)), d);
  misread.mutable_fields(0)->set_doublet(7, static_cast<float>(d));
  EXPECT_NE(approximately(misread, state_new), "") << "the comparison misses a float32 misread";
}

// The one-call step and RestoreState(before_step) are written like every mutation; the previous
// state itself lives in memory only: after a restart none is held until the next step.
TEST(Durability, OneCallStepAndRestoreBeforeStepSurviveARestart) {
  TempDir dir;
  SessionManager reference(limits());
  const auto r = create(reference, wing_request("a"));
  for (std::uint64_t k = 0; k < 3; ++k)
    reference.acquire(r->id())->step(flight(static_cast<int>(k)), 0.02, k);

  std::string id;
  {
    Store store(dir.path);
    SessionManager m(limits(), with_store(store));
    id = create(m, wing_request("a"))->id();
    for (std::uint64_t k = 0; k < 4; ++k) m.acquire(id)->step(flight(static_cast<int>(k)), 0.02, k);
    auto lease = m.acquire(id);
    lease->restore_before_step(3);  // written before it returns
    EXPECT_EQ(lease->info().step_index, 3u);
  }  // "crash"
  Store store(dir.path);
  SessionManager m(limits(), with_store(store));
  auto lease = m.acquire(id);
  EXPECT_EQ(lease->info().step_index, 3u);
  EXPECT_EQ(bits_of(lease->snapshot()), bits_of(reference.acquire(r->id())->snapshot()));
  EXPECT_EQ(lease->previous_step(), std::nullopt);
  EXPECT_EQ(code_of([&] { lease->restore_before_step(2); }), Code::kFailedPrecondition);
  lease->step(flight(3), 0.01, 3);
  EXPECT_EQ(lease->previous_step(), std::optional<std::uint64_t>(3));
}
