// Record encoding and decoding; see record.h for the layout and the contract.
#include "vortexd/session/record.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cstring>
#include <limits>

namespace vortexd::session::record {

static_assert(std::endian::native == std::endian::little, "record.cpp assumes a little-endian host");

namespace {

constexpr std::size_t kHeader = 3 + 1 + 2 + 2 + 8;
constexpr std::size_t kTrailer = 4;

[[noreturn]] void lost(const std::string& message) {
  throw SessionError(Code::kDataLoss, "stored record: " + message);
}

std::array<std::uint32_t, 256> make_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}

class Writer {
 public:
  explicit Writer(Kind kind) {
    out_.append("VXR");
    out_.push_back(static_cast<char>(kind));
    u16(kFormatVersion);
    u16(0);
    u64(0);  // payload length, patched by finish()
  }
  template <class T>
  void raw(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    char buf[sizeof(T)];
    std::memcpy(buf, &v, sizeof(T));
    out_.append(buf, sizeof(T));
  }
  void u8(std::uint8_t v) { raw(v); }
  void u16(std::uint16_t v) { raw(v); }
  void u32(std::uint32_t v) { raw(v); }
  void u64(std::uint64_t v) { raw(v); }
  void i64(std::int64_t v) { raw(v); }
  void f64(double v) { raw(v); }
  void boolean(bool v) { u8(v ? 1 : 0); }
  void count(std::size_t n) { u64(static_cast<std::uint64_t>(n)); }
  void str(std::string_view s) {
    count(s.size());
    out_.append(s.data(), s.size());
  }
  void vec3(const Vector3& v) {
    f64(v.x());
    f64(v.y());
    f64(v.z());
  }
  void vec3s(const std::vector<Vector3>& v) {
    count(v.size());
    for (const auto& x : v) vec3(x);
  }
  void doubles(const double* p, std::size_t n) {
    count(n);
    out_.append(reinterpret_cast<const char*>(p), n * sizeof(double));
  }
  void vecx(const Eigen::VectorXd& v) { doubles(v.data(), static_cast<std::size_t>(v.size())); }
  std::string finish() {
    const std::uint64_t payload = out_.size() - kHeader;
    std::memcpy(out_.data() + 8, &payload, sizeof payload);
    const std::uint32_t crc = crc32(out_);
    u32(crc);
    return std::move(out_);
  }

 private:
  std::string out_;
};

class Reader {
 public:
  Reader(std::string_view record, Kind kind) {
    if (record.size() < kHeader + kTrailer)
      lost("truncated (" + std::to_string(record.size()) + " bytes, less than a header)");
    if (record.substr(0, 3) != "VXR") lost("bad magic");
    if (static_cast<std::uint8_t>(record[3]) != static_cast<std::uint8_t>(kind))
      lost("kind " + std::to_string(static_cast<unsigned char>(record[3])) + ", expected " +
           std::to_string(static_cast<unsigned>(kind)));
    std::uint16_t version = 0, reserved = 0;
    std::uint64_t payload = 0;
    std::memcpy(&version, record.data() + 4, 2);
    std::memcpy(&reserved, record.data() + 6, 2);
    std::memcpy(&payload, record.data() + 8, 8);
    if (payload != record.size() - kHeader - kTrailer)
      lost("length " + std::to_string(payload) + " does not match the record's " +
           std::to_string(record.size() - kHeader - kTrailer) + " payload bytes (truncated?)");
    std::uint32_t stored = 0;
    std::memcpy(&stored, record.data() + record.size() - kTrailer, 4);
    if (stored != crc32(record.substr(0, record.size() - kTrailer))) lost("checksum mismatch");
    if (version < kOldestFormatVersion || version > kFormatVersion)
      lost("format version " + std::to_string(version) + " (this daemon reads " +
           std::to_string(kOldestFormatVersion) + " to " + std::to_string(kFormatVersion) + ")");
    version_ = version;
    if (reserved != 0) lost("reserved header bits set");
    p_ = record.data() + kHeader;
    end_ = record.data() + record.size() - kTrailer;
  }
  template <class T>
  T raw() {
    if (static_cast<std::size_t>(end_ - p_) < sizeof(T)) lost("payload ends early");
    T v;
    std::memcpy(&v, p_, sizeof(T));
    p_ += sizeof(T);
    return v;
  }
  std::uint8_t u8() { return raw<std::uint8_t>(); }
  std::uint32_t u32() { return raw<std::uint32_t>(); }
  std::uint64_t u64() { return raw<std::uint64_t>(); }
  std::int64_t i64() { return raw<std::int64_t>(); }
  double f64() { return raw<double>(); }
  bool boolean() {
    const std::uint8_t v = u8();
    if (v > 1) lost("flag byte " + std::to_string(v));
    return v == 1;
  }
  /// A count of elements of at least `element_bytes` each: never more than the bytes left.
  std::size_t count(std::size_t element_bytes) {
    const std::uint64_t n = u64();
    const auto left = static_cast<std::uint64_t>(end_ - p_);
    if (element_bytes > 0 && n > left / element_bytes)
      lost("count " + std::to_string(n) + " exceeds the bytes left");
    return static_cast<std::size_t>(n);
  }
  std::string str() {
    const std::size_t n = count(1);
    std::string s(p_, n);
    p_ += n;
    return s;
  }
  Vector3 vec3() {
    const double x = f64(), y = f64(), z = f64();
    return {x, y, z};
  }
  std::vector<Vector3> vec3s() {
    std::vector<Vector3> v(count(24));
    for (auto& x : v) x = vec3();
    return v;
  }
  std::vector<double> doubles() {
    std::vector<double> v(count(8));
    if (!v.empty()) std::memcpy(v.data(), p_, v.size() * 8);
    p_ += v.size() * 8;
    return v;
  }
  Eigen::VectorXd vecx() {
    const std::size_t n = count(8);
    Eigen::VectorXd v(static_cast<Eigen::Index>(n));
    if (n > 0) std::memcpy(v.data(), p_, n * 8);
    p_ += n * 8;
    return v;
  }
  int i32() {
    const std::int64_t v = i64();
    if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
      lost("integer out of range");
    return static_cast<int>(v);
  }
  void done() const {
    if (p_ != end_) lost(std::to_string(end_ - p_) + " trailing bytes");
  }
  std::uint16_t version() const { return version_; }

 private:
  std::uint16_t version_ = kFormatVersion;
  const char* p_ = nullptr;
  const char* end_ = nullptr;
};

void write_coefficients(Writer& w, const panel::Coefficients& c) {
  for (double v : c.force) w.f64(v);
  for (double v : c.moment) w.f64(v);
}
void read_coefficients(Reader& r, panel::Coefficients& c) {
  for (double& v : c.force) v = r.f64();
  for (double& v : c.moment) v = r.f64();
}

void write_state(Writer& w, const panel::State& s) {
  w.f64(s.time);
  w.i64(s.step_index);
  w.vec3(s.wind);
  w.count(s.bodies.size());
  for (const auto& b : s.bodies) {
    w.vec3(b.pose.position);
    const auto& q = b.pose.attitude.coeffs();  // x, y, z, w
    for (int k = 0; k < 4; ++k) w.f64(q[k]);
    w.vec3(b.velocity);
    w.vec3(b.angular_velocity);
    w.count(b.surface_nodes.size());
    for (const auto& nodes : b.surface_nodes) w.vec3s(nodes);
    w.count(b.surface_node_velocities.size());  // (version >= 2)
    for (const auto& v : b.surface_node_velocities) w.vec3s(v);
  }
  w.count(s.wakes.size());
  for (const auto& wk : s.wakes) {
    w.i64(wk.slots);
    w.vec3s(wk.nodes);
    w.doubles(wk.strength.data(), wk.strength.size());
    w.boolean(wk.steady);
  }
  w.boolean(s.solved);
  w.vecx(s.doublet);
  w.vecx(s.source);
  w.vecx(s.dphi_dt);
  w.vecx(s.pressure);
  w.vec3s(s.surface_velocity);
  w.vecx(s.previous_doublet);  // (version >= 3)
  w.f64(s.previous_dt);
}

panel::State read_state(Reader& r) {
  panel::State s;
  s.time = r.f64();
  s.step_index = static_cast<long>(r.i64());
  s.wind = r.vec3();
  s.bodies.resize(r.count(3 * 24 + 32));
  for (auto& b : s.bodies) {
    b.pose.position = r.vec3();
    auto& q = b.pose.attitude.coeffs();
    for (int k = 0; k < 4; ++k) q[k] = r.f64();
    b.velocity = r.vec3();
    b.angular_velocity = r.vec3();
    b.surface_nodes.resize(r.count(8));
    for (auto& nodes : b.surface_nodes) nodes = r.vec3s();
    if (r.version() >= 2) {
      b.surface_node_velocities.resize(r.count(8));
      for (auto& v : b.surface_node_velocities) v = r.vec3s();
    }
  }
  s.wakes.resize(r.count(8 + 8 + 8 + 1));
  for (auto& wk : s.wakes) {
    wk.slots = r.i32();
    wk.nodes = r.vec3s();
    wk.strength = r.doubles();
    wk.steady = r.boolean();
  }
  s.solved = r.boolean();
  s.doublet = r.vecx();
  s.source = r.vecx();
  s.dphi_dt = r.vecx();
  s.pressure = r.vecx();
  s.surface_velocity = r.vec3s();
  if (r.version() >= 3) {
    s.previous_doublet = r.vecx();
    s.previous_dt = r.f64();
  }
  return s;
}

void write_loads(Writer& w, const panel::BodyLoads& l) {
  w.vec3(l.force);
  w.vec3(l.moment);
  w.vec3(l.reference_point);
  w.f64(l.dynamic_pressure);
  for (int k = 0; k < 9; ++k) w.f64(l.wind_axes.data()[k]);
  write_coefficients(w, l.wind);
  write_coefficients(w, l.body);
  w.f64(l.CL_trefftz);
  w.f64(l.CDi_trefftz);
}

panel::BodyLoads read_loads(Reader& r) {
  panel::BodyLoads l;
  l.force = r.vec3();
  l.moment = r.vec3();
  l.reference_point = r.vec3();
  l.dynamic_pressure = r.f64();
  for (int k = 0; k < 9; ++k) l.wind_axes.data()[k] = r.f64();
  read_coefficients(r, l.wind);
  read_coefficients(r, l.body);
  l.CL_trefftz = r.f64();
  l.CDi_trefftz = r.f64();
  return l;
}

void write_summary(Writer& w, const panel::SolveSummary& s) {
  w.i64(s.iterations);
  w.f64(s.residual);
  w.boolean(s.converged);
  w.f64(s.assembly_seconds);
  w.f64(s.solve_seconds);
  w.f64(s.wake_seconds);
  w.f64(s.total_seconds);
  w.i64(s.wake_panels);
  w.str(s.message);
}

panel::SolveSummary read_summary(Reader& r) {
  panel::SolveSummary s;
  s.iterations = r.i32();
  s.residual = r.f64();
  s.converged = r.boolean();
  s.assembly_seconds = r.f64();
  s.solve_seconds = r.f64();
  s.wake_seconds = r.f64();
  s.total_seconds = r.f64();
  s.wake_panels = r.i32();
  s.message = r.str();
  return s;
}

void write_info(Writer& w, const Info& i) {
  w.str(i.id);
  w.str(i.label);
  w.f64(i.time);
  w.u64(i.step_index);
  w.i64(i.panels);
  w.i64(i.wake_panels);
  w.i64(i.saved_states);
  w.count(i.bodies.size());
  for (const auto& b : i.bodies) w.str(b);
}

Info read_info(Reader& r) {
  Info i;
  i.id = r.str();
  i.label = r.str();
  i.time = r.f64();
  i.step_index = r.u64();
  i.panels = r.i32();
  i.wake_panels = r.i32();
  i.saved_states = r.i32();
  i.bodies.resize(r.count(8));
  for (auto& b : i.bodies) b = r.str();
  return i;
}

}  // namespace

std::uint32_t crc32(std::string_view bytes) {
  static const std::array<std::uint32_t, 256> table = make_table();
  std::uint32_t c = 0xFFFFFFFFu;
  for (const char ch : bytes) c = table[(c ^ static_cast<std::uint8_t>(ch)) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::string encode_snapshot(const SessionSnapshot& snapshot) {
  Writer w(Kind::kSnapshot);
  write_state(w, snapshot.state);
  w.count(snapshot.amplitudes.size());
  for (const auto& a : snapshot.amplitudes) w.doubles(a.data(), a.size());
  w.count(snapshot.rates.size());  // (version >= 2)
  for (const auto& a : snapshot.rates) w.doubles(a.data(), a.size());
  w.f64(snapshot.last_dt);
  w.boolean(snapshot.last_step.has_value());
  if (snapshot.last_step) {
    const StepResult& s = *snapshot.last_step;
    w.f64(s.time);
    w.u64(s.step_index);
    w.count(s.bodies.size());
    for (const auto& b : s.bodies) w.str(b);
    w.count(s.loads.size());
    for (const auto& l : s.loads) write_loads(w, l);
    write_summary(w, s.summary);
    w.boolean(s.replayed);
  }
  return w.finish();
}

SessionSnapshot decode_snapshot(std::string_view bytes) {
  Reader r(bytes, Kind::kSnapshot);
  SessionSnapshot out;
  out.state = read_state(r);
  out.amplitudes.resize(r.count(8));
  for (auto& a : out.amplitudes) a = r.doubles();
  if (r.version() >= 2) {
    out.rates.resize(r.count(8));
    for (auto& a : out.rates) a = r.doubles();
  } else {
    out.rates = out.amplitudes;
    for (auto& a : out.rates) std::fill(a.begin(), a.end(), 0.0);
  }
  out.last_dt = r.f64();
  if (r.boolean()) {
    StepResult s;
    s.time = r.f64();
    s.step_index = r.u64();
    s.bodies.resize(r.count(8));
    for (auto& b : s.bodies) b = r.str();
    s.loads.resize(r.count(8 * 30));
    for (auto& l : s.loads) l = read_loads(r);
    s.summary = read_summary(r);
    s.replayed = r.boolean();
    out.last_step = std::move(s);
  }
  r.done();
  return out;
}

std::string encode_info(const std::string& owner, const Info& info) {
  Writer w(Kind::kInfo);
  w.str(owner);
  write_info(w, info);
  return w.finish();
}

StoredInfo decode_info(std::string_view bytes) {
  Reader r(bytes, Kind::kInfo);
  StoredInfo out;
  out.owner = r.str();
  out.info = read_info(r);
  r.done();
  return out;
}

std::string encode_recipe(const std::string& owner, std::string_view bytes) {
  Writer w(Kind::kRecipe);
  w.str(owner);
  w.str(bytes);
  return w.finish();
}

Recipe decode_recipe(std::string_view bytes) {
  Reader r(bytes, Kind::kRecipe);
  Recipe out;
  out.owner = r.str();
  out.bytes = r.str();
  r.done();
  return out;
}

}  // namespace vortexd::session::record
