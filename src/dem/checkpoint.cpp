#include "dem/checkpoint.hpp"

#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include <fmt/format.h>

#include "core/error.hpp"
#include "core/machine_memory.hpp"
#include "io/read_file.hpp"
#include "io/atomic_file.hpp"
#include "io/hash.hpp"

namespace helica {

namespace {

// Eigen's fixed-size types are plain arrays of doubles with user-declared copies, so they are
// not "trivially copyable" in the language sense but are byte-copyable in practice.
template <class T>
constexpr bool kByteCopyable = std::is_trivially_copyable_v<T> || std::is_same_v<T, Vec3> ||
                               std::is_same_v<T, Quat> || std::is_same_v<T, ContactHistory> ||
                               std::is_same_v<T, ClumpSphere> ||
                               std::is_same_v<T, MeshContactSlot>;

// BodyKinematics has alignment padding before its quaternion, so it is stored as 13 doubles
// (position, orientation w x y z, velocity, angular velocity) to keep the bytes defined.
std::vector<double> pack_kinematics(const std::vector<BodyKinematics>& ks) {
  std::vector<double> out;
  out.reserve(13 * ks.size());
  for (const auto& k : ks) {
    out.insert(out.end(), {k.position.x(), k.position.y(), k.position.z(), k.orientation.w(), k.orientation.x(),
                           k.orientation.y(), k.orientation.z(), k.velocity.x(), k.velocity.y(), k.velocity.z(),
                           k.angular_velocity.x(), k.angular_velocity.y(), k.angular_velocity.z()});
  }
  return out;
}

std::vector<BodyKinematics> unpack_kinematics(const std::vector<double>& v) {
  std::vector<BodyKinematics> out(v.size() / 13);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const double* d = v.data() + 13 * i;
    out[i].position = Vec3(d[0], d[1], d[2]);
    out[i].orientation = Quat(d[3], d[4], d[5], d[6]);
    out[i].velocity = Vec3(d[7], d[8], d[9]);
    out[i].angular_velocity = Vec3(d[10], d[11], d[12]);
  }
  return out;
}

constexpr char kMagic[8] = {'H', 'E', 'L', 'I', 'C', 'A', 'C', 'K'};

// Serialises into bytes(), or only counts them (counting()), or streams them to a file with
// their checksum (a checkpoint of a large bed is never held in memory a second time).
class Writer {
 public:
  Writer() = default;
  explicit Writer(AtomicFileWriter& file) : file_(&file) {}
  static Writer counting() {
    Writer w;
    w.counting_ = true;
    return w;
  }
  template <class T>
  void pod(const T& v) {
    static_assert(kByteCopyable<T>);
    raw(&v, sizeof(T));
  }
  template <class T, class A>
  void vec(const std::vector<T, A>& v) {
    static_assert(kByteCopyable<T>);
    pod<std::uint64_t>(v.size());
    raw(v.data(), v.size() * sizeof(T));
  }
  void str(const std::string& s) {
    pod<std::uint64_t>(s.size());
    raw(s.data(), s.size());
  }
  std::string& bytes() { return buf_; }
  std::uint64_t size() const { return size_; }
  std::uint64_t checksum() const { return sum_; }  // of what went to the file

 private:
  void raw(const void* data, std::size_t n) {
    size_ += n;
    if (file_ != nullptr) {
      file_->write(data, n);
      sum_ = fnv1a64(data, n, sum_);
    } else if (!counting_) {
      buf_.append(static_cast<const char*>(data), n);
    }
  }
  std::string buf_;
  AtomicFileWriter* file_ = nullptr;
  bool counting_ = false;
  std::uint64_t size_ = 0;
  std::uint64_t sum_ = fnv1a64(nullptr, 0);
};

class Reader {
 public:
  Reader(const std::string& path, const char* data, std::size_t size) : path_(path), p_(data), end_(data + size) {}
  template <class T>
  T pod() {
    T v;
    need(sizeof(T));
    std::memcpy(static_cast<void*>(&v), p_, sizeof(T));
    p_ += sizeof(T);
    return v;
  }
  template <class T, class A = std::allocator<T>>
  std::vector<T, A> vec() {
    const auto n = pod<std::uint64_t>();
    if (n > static_cast<std::uint64_t>(end_ - p_) / sizeof(T)) fail("array length exceeds the file");
    std::vector<T, A> v(n);
    if (n > 0) std::memcpy(static_cast<void*>(v.data()), p_, n * sizeof(T));  // an empty vector's data() may be null
    p_ += n * sizeof(T);
    return v;
  }
  std::string str() {
    const auto n = pod<std::uint64_t>();
    need(n);
    std::string s(p_, n);
    p_ += n;
    return s;
  }
  bool done() const { return p_ == end_; }
  [[noreturn]] void fail(const std::string& why) const {
    throw Error(fmt::format("{}: invalid checkpoint: {}", path_, why));
  }

 private:
  void need(std::size_t n) const {
    if (static_cast<std::size_t>(end_ - p_) < n) fail("unexpected end of data");
  }
  std::string path_;
  const char* p_;
  const char* end_;
};

void write_state(Writer& w, const DemState& s) {
  w.pod(s.time);
  w.pod(s.step);
  w.vec(s.body_x);
  w.vec(s.body_v);
  w.vec(s.body_w);
  w.vec(s.body_q);
  w.vec(s.body_force);
  w.vec(s.body_torque);
  w.vec(s.body_mass);
  w.vec(s.body_inertia);
  w.vec(s.body_first_sphere);
  w.vec(s.body_sphere_count);
  w.vec(s.body_shape);
  w.vec(s.body_scale);
  w.vec(s.body_id);
  w.vec(s.sphere_x);
  w.vec(s.sphere_offset);
  w.vec(s.sphere_radius);
  w.vec(s.sphere_body);
  w.vec(s.sphere_material);
  w.vec(s.sphere_id);
  const auto& n = s.neighbours;
  w.pod<std::uint8_t>(n.valid ? 1 : 0);
  w.pod(n.builds);
  w.vec(n.pair_start);
  w.vec(n.pair_j);
  w.vec(n.pair_history);
  w.vec(n.wall_start);
  w.vec(n.wall_index);
  w.vec(n.wall_history);
  w.vec(n.mesh_start);
  w.vec(n.mesh_body);
  w.vec(n.mesh_slots);
  w.pod(n.mesh_build_time);
  w.vec(pack_kinematics(n.mesh_kinematics_at_build));
  w.vec(n.position_at_build);
  w.pod(s.next_body_id);
  w.pod(s.next_sphere_id);
  w.str(s.rng_state);
  w.vec(pack_kinematics(s.coupled_kinematics));
  w.vec(s.coupled_time);
  w.vec(n.moving_at_build);
}

DemState read_state(Reader& r, std::uint32_t version) {
  DemState s;
  s.time = r.pod<double>();
  s.step = r.pod<std::int64_t>();
  s.body_x = r.vec<Vec3>();
  s.body_v = r.vec<Vec3>();
  s.body_w = r.vec<Vec3>();
  s.body_q = r.vec<Quat>();
  s.body_force = r.vec<Vec3, RebuiltVec3Array::allocator_type>();
  s.body_torque = r.vec<Vec3, RebuiltVec3Array::allocator_type>();
  s.body_mass = r.vec<double>();
  s.body_inertia = r.vec<Vec3>();
  s.body_first_sphere = r.vec<std::uint32_t>();
  s.body_sphere_count = r.vec<std::uint32_t>();
  s.body_shape = r.vec<std::uint32_t>();
  s.body_scale = r.vec<double>();
  s.body_id = r.vec<std::uint32_t>();
  s.sphere_x = r.vec<Vec3>();
  s.sphere_offset = r.vec<Vec3>();
  s.sphere_radius = r.vec<double>();
  s.sphere_body = r.vec<std::uint32_t>();
  s.sphere_material = r.vec<std::int32_t>();
  s.sphere_id = r.vec<std::uint32_t>();
  auto& n = s.neighbours;
  n.valid = r.pod<std::uint8_t>() != 0;
  n.builds = r.pod<std::int64_t>();
  n.pair_start = r.vec<std::uint32_t>();
  n.pair_j = r.vec<std::uint32_t>();
  n.pair_history = r.vec<ContactHistory, decltype(n.pair_history)::allocator_type>();
  n.wall_start = r.vec<std::uint32_t>();
  n.wall_index = r.vec<std::uint16_t>();
  n.wall_history = r.vec<ContactHistory>();
  n.mesh_start = r.vec<std::uint32_t>();
  n.mesh_body = r.vec<std::uint16_t>();
  n.mesh_slots = r.vec<MeshContactSlot>();
  n.mesh_build_time = r.pod<double>();
  if (version >= 3) {
    const auto packed = r.vec<double>();
    if (packed.size() % 13 != 0) r.fail("inconsistent array sizes (body poses at build)");
    n.mesh_kinematics_at_build = unpack_kinematics(packed);
  }
  n.position_at_build = r.vec<Vec3, RebuiltVec3Array::allocator_type>();
  s.next_body_id = r.pod<std::uint32_t>();
  s.next_sphere_id = r.pod<std::uint32_t>();
  s.rng_state = r.str();
  if (version >= 3) {
    const auto packed = r.vec<double>();
    if (packed.size() % 13 != 0) r.fail("inconsistent array sizes (coupled body poses)");
    s.coupled_kinematics = unpack_kinematics(packed);
    s.coupled_time = r.vec<double>();
    if (s.coupled_kinematics.size() != s.coupled_time.size()) r.fail("inconsistent array sizes (coupled bodies)");
  }
  if (version >= 4) n.moving_at_build = r.vec<std::uint8_t>();
  // Cross-check sizes so a damaged but checksum-colliding file cannot index out of range.
  const std::size_t nb = s.body_x.size(), ns = s.sphere_x.size();
  auto same = [&](std::size_t a, std::size_t b, const char* what) {
    if (a != b) r.fail(fmt::format("inconsistent array sizes ({})", what));
  };
  for (std::size_t k : {s.body_v.size(), s.body_w.size(), s.body_q.size(), s.body_force.size(), s.body_torque.size(),
                        s.body_mass.size(), s.body_inertia.size(), s.body_first_sphere.size(),
                        s.body_sphere_count.size(), s.body_shape.size(), s.body_scale.size(), s.body_id.size()}) {
    same(k, nb, "bodies");
  }
  for (std::size_t k : {s.sphere_offset.size(), s.sphere_radius.size(), s.sphere_body.size(),
                        s.sphere_material.size(), s.sphere_id.size()}) {
    same(k, ns, "spheres");
  }
  for (std::uint32_t b : s.sphere_body) {
    if (b >= nb) r.fail("sphere refers to a missing body");
  }
  // Each body's spheres: a non-empty range inside the sphere arrays whose spheres name it.
  for (std::size_t b = 0; b < nb; ++b) {
    const std::uint64_t first = s.body_first_sphere[b], count = s.body_sphere_count[b];
    if (count == 0 || first + count > ns) r.fail(fmt::format("body {} refers to spheres outside the sphere arrays", b));
    for (std::uint64_t k = first; k < first + count; ++k) {
      if (s.sphere_body[k] != b) r.fail(fmt::format("body {} and its spheres do not match", b));
    }
  }
  // Offsets into the candidate lists never run backwards (a loop over one sphere's candidates
  // would otherwise run past the list).
  const auto ascending = [&](const auto& offsets, const char* what) {
    for (std::size_t k = 1; k < offsets.size(); ++k) {
      if (offsets[k] < offsets[k - 1]) r.fail(fmt::format("{} offsets run backwards", what));
    }
  };
  if (n.valid) {
    ascending(n.pair_start, "neighbour list");
    ascending(n.wall_start, "wall candidate");
    ascending(n.mesh_start, "mesh candidate");
    same(n.pair_start.size(), ns + 1, "pair index");
    same(n.wall_start.size(), ns + 1, "wall index");
    same(n.pair_history.size(), n.pair_j.size(), "pair history");
    same(n.wall_history.size(), n.wall_index.size(), "wall history");
    same(n.position_at_build.size(), ns, "build positions");
    if (!n.moving_at_build.empty()) same(n.moving_at_build.size(), nb, "grains moving at build");
    same(n.mesh_start.size(), ns + 1, "mesh index");
    same(n.mesh_slots.size(), n.mesh_body.size() * kMeshSlots, "mesh history");
    if (n.mesh_start.back() != n.mesh_body.size()) r.fail("mesh candidate offsets do not match");
    if (n.pair_start.back() != n.pair_j.size() || n.wall_start.back() != n.wall_index.size()) {
      r.fail("neighbour list offsets do not match");
    }
    for (std::uint32_t j : n.pair_j) {
      if (j >= ns) r.fail("neighbour refers to a missing sphere");
    }
  }
  return s;
}

}  // namespace

std::string serialize_state(const DemState& state) {
  Writer w;
  write_state(w, state);
  return std::move(w.bytes());
}

DemState deserialize_state(const std::string& bytes, const std::string& what) {
  Reader r(what, bytes.data(), bytes.size());
  DemState state = read_state(r, kCheckpointVersion);
  if (!r.done()) r.fail("trailing bytes after the state");
  return state;
}

void save_checkpoint(const std::string& path, const CheckpointData& data) {
  save_checkpoint(path, data.state, data.shapes, data.material_names, data.metadata_json, data.coupling_state,
                  data.job_state);
}

void save_checkpoint(const std::string& path, const DemState& state, const std::vector<ParticleShape>& shapes,
                     const std::vector<std::string>& material_names, const std::string& metadata_json,
                     const std::string& coupling_state, const std::string& job_state) {
  const auto payload = [&](Writer& w) {
    w.pod<std::uint64_t>(shapes.size());
    for (const auto& sh : shapes) {
      w.str(sh.name);
      w.vec(sh.spheres);
      w.pod(sh.volume);
      w.pod(sh.inertia_per_density);
      w.pod(sh.bounding_radius);
      w.pod(sh.min_sphere_radius);
    }
    w.pod<std::uint64_t>(material_names.size());
    for (const auto& m : material_names) w.str(m);
    w.str(metadata_json);
    write_state(w, state);
    w.str(coupling_state);
    w.str(job_state);
  };
  // The header holds the payload's size, so it is counted first; then the bytes are streamed.
  Writer counted = Writer::counting();
  payload(counted);
  AtomicFileWriter file(path, Durability::synced);
  file.write(kMagic, sizeof(kMagic));
  const std::uint32_t version = kCheckpointVersion;
  file.write(&version, sizeof(version));
  const std::uint64_t size = counted.size();
  file.write(&size, sizeof(size));
  Writer w(file);
  payload(w);
  if (w.size() != size) throw std::logic_error("save_checkpoint: the payload changed between its count and its write");
  const std::uint64_t sum = w.checksum();
  file.write(&sum, sizeof(sum));
  file.commit();
}

CheckpointData load_checkpoint(const std::string& path) {
  // Read in one piece into a string of the file's size (a stream buffer copied it twice); a
  // checkpoint is state this machine held, so one larger than its memory is not one of ours.
  return parse_checkpoint(read_regular_file(path, "a checkpoint", usable_memory_bytes()), path);
}

CheckpointData parse_checkpoint(const std::string& file, const std::string& path) {
  const std::size_t header = sizeof(kMagic) + sizeof(std::uint32_t) + sizeof(std::uint64_t);
  if (file.size() < header + sizeof(std::uint64_t) || std::memcmp(file.data(), kMagic, sizeof(kMagic)) != 0) {
    throw Error(fmt::format("{}: not a Helica checkpoint (bad magic or too short)", path));
  }
  std::uint32_t version;
  std::memcpy(&version, file.data() + sizeof(kMagic), sizeof(version));
  if (version < kOldestCheckpointVersion || version > kCheckpointVersion) {
    throw Error(fmt::format("{}: checkpoint version {} is not supported (this build reads versions {}-{})", path,
                            version, kOldestCheckpointVersion, kCheckpointVersion));
  }
  std::uint64_t size;
  std::memcpy(&size, file.data() + sizeof(kMagic) + sizeof(version), sizeof(size));
  if (file.size() != header + size + sizeof(std::uint64_t)) {
    throw Error(fmt::format("{}: checkpoint is truncated or has trailing data ({} bytes, expected {})", path,
                            file.size(), header + size + sizeof(std::uint64_t)));
  }
  std::uint64_t sum;
  std::memcpy(&sum, file.data() + header + size, sizeof(sum));
  if (fnv1a64(file.data() + header, size) != sum) {
    throw Error(fmt::format("{}: checkpoint checksum mismatch (file is corrupt)", path));
  }
  Reader r(path, file.data() + header, size);
  CheckpointData d;
  const auto nshapes = r.pod<std::uint64_t>();
  if (nshapes > 1u << 20) r.fail("implausible shape count");
  for (std::uint64_t i = 0; i < nshapes; ++i) {
    ParticleShape sh;
    sh.name = r.str();
    sh.spheres = r.vec<ClumpSphere>();
    sh.volume = r.pod<double>();
    sh.inertia_per_density = r.pod<Vec3>();
    sh.bounding_radius = r.pod<double>();
    sh.min_sphere_radius = r.pod<double>();
    d.shapes.push_back(std::move(sh));
  }
  const auto nmat = r.pod<std::uint64_t>();
  if (nmat > 1u << 16) r.fail("implausible material count");
  for (std::uint64_t i = 0; i < nmat; ++i) d.material_names.push_back(r.str());
  d.metadata_json = r.str();
  d.state = read_state(r, version);
  if (version >= 3) d.coupling_state = r.str();
  if (version >= 5) d.job_state = r.str();
  if (!r.done()) r.fail("trailing bytes after the state");
  for (std::uint32_t s : d.state.body_shape) {
    if (s >= d.shapes.size()) r.fail("body refers to a missing shape");
  }
  for (std::int32_t m : d.state.sphere_material) {
    if (m < 0 || static_cast<std::size_t>(m) >= d.material_names.size()) r.fail("sphere refers to a missing material");
  }
  return d;
}

}  // namespace helica
