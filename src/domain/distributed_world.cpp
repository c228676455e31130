#include "domain/distributed_world.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include "core/error.hpp"
#include "core/wall_clock.hpp"
#include "dem/checkpoint.hpp"

namespace helica {

// The records and walks of the decomposition (named, so that the class can hold its parcels).
namespace domain_detail {

// Plain little-endian records between ranks of one build (the same program on every rank).
class Writer {
 public:
  explicit Writer(std::string& out) : out_(out) {}
  template <class T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void vec(const Vec3& v) {
    put(v.x()), put(v.y()), put(v.z());
  }

 private:
  std::string& out_;
};

class Reader {
 public:
  explicit Reader(const std::string& in) : in_(in) {}
  template <class T>
  T get() {
    static_assert(std::is_trivially_copyable_v<T>);
    if (at_ + sizeof(T) > in_.size()) throw Error("domain decomposition: a message between ranks is cut short");
    T v;
    std::memcpy(&v, in_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  Vec3 vec() {
    const double x = get<double>(), y = get<double>(), z = get<double>();
    return {x, y, z};
  }
  bool done() const { return at_ == in_.size(); }

 private:
  const std::string& in_;
  std::size_t at_ = 0;
};

// One grain with its spheres, as it travels.
struct GrainRecord {
  std::uint32_t id = 0, shape = 0;
  Vec3 x, v, w, force, torque, inertia;
  Quat q;
  double mass = 0, scale = 0;
  // Whether it moved at the last build (the active region's flag): 0 or 1; -1 not recorded.
  std::int8_t moving = -1;
  struct Sphere {
    std::uint32_t id;
    std::int32_t material;
    Vec3 x, offset, at_build;
    double radius;
  };
  std::vector<Sphere> spheres;
};

struct PairRecord {
  std::uint32_t a, b;  // sphere ids; the history is oriented from a to b
  Vec3 hist;
};
struct WallRecord {
  std::uint32_t sphere;
  std::uint16_t wall;
  Vec3 hist;
};
struct MeshRecord {
  std::uint32_t sphere;
  std::uint16_t body;
  std::array<MeshContactSlot, kMeshSlots> slots;
};

GrainRecord grain_of(const DemState& st, std::size_t b) {
  GrainRecord g;
  g.id = st.body_id[b];
  g.shape = st.body_shape[b];
  g.x = st.body_x[b], g.v = st.body_v[b], g.w = st.body_w[b];
  g.force = st.body_force.size() == st.body_count() ? st.body_force[b] : Vec3::Zero();
  g.torque = st.body_torque.size() == st.body_count() ? st.body_torque[b] : Vec3::Zero();
  g.inertia = st.body_inertia[b];
  g.q = st.body_q[b];
  g.mass = st.body_mass[b];
  g.scale = st.body_scale[b];
  const bool built = st.neighbours.position_at_build.size() == st.sphere_count();
  if (st.neighbours.moving_at_build.size() == st.body_count()) g.moving = static_cast<std::int8_t>(st.neighbours.moving_at_build[b]);
  for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) {
    const std::uint32_t s = st.body_first_sphere[b] + k;
    g.spheres.push_back({st.sphere_id[s], st.sphere_material[s], st.sphere_x[s], st.sphere_offset[s],
                         built ? Vec3(st.neighbours.position_at_build[s]) : st.sphere_x[s], st.sphere_radius[s]});
  }
  return g;
}

void write_grain(Writer& w, const GrainRecord& g) {
  w.put(g.id), w.put(g.shape), w.put(static_cast<std::uint32_t>(g.spheres.size()));
  for (const Vec3* v : {&g.x, &g.v, &g.w, &g.force, &g.torque, &g.inertia}) w.vec(*v);
  w.put(g.q.x()), w.put(g.q.y()), w.put(g.q.z()), w.put(g.q.w());
  w.put(g.mass), w.put(g.scale), w.put(g.moving);
  for (const auto& s : g.spheres) {
    w.put(s.id), w.put(s.material);
    w.vec(s.x), w.vec(s.offset), w.vec(s.at_build);
    w.put(s.radius);
  }
}

GrainRecord read_grain(Reader& r) {
  GrainRecord g;
  g.id = r.get<std::uint32_t>();
  g.shape = r.get<std::uint32_t>();
  const auto n = r.get<std::uint32_t>();
  for (Vec3* v : {&g.x, &g.v, &g.w, &g.force, &g.torque, &g.inertia}) *v = r.vec();
  const double qx = r.get<double>(), qy = r.get<double>(), qz = r.get<double>(), qw = r.get<double>();
  g.q = Quat(qw, qx, qy, qz);
  g.mass = r.get<double>();
  g.scale = r.get<double>();
  g.moving = r.get<std::int8_t>();
  g.spheres.resize(n);
  for (auto& s : g.spheres) {
    s.id = r.get<std::uint32_t>();
    s.material = r.get<std::int32_t>();
    s.x = r.vec(), s.offset = r.vec(), s.at_build = r.vec();
    s.radius = r.get<double>();
  }
  return g;
}

// What one rank sends another at a migration (or a gather): grains it will own, ghosts, and
// the histories that go with them.
struct Parcel {
  std::vector<GrainRecord> owned, ghosts;
  std::vector<PairRecord> pairs;
  std::vector<WallRecord> walls;
  std::vector<MeshRecord> mesh;
};

std::string pack(const Parcel& p) {
  std::string out;
  Writer w(out);
  for (const auto* list : {&p.owned, &p.ghosts}) {
    w.put(static_cast<std::uint64_t>(list->size()));
    for (const GrainRecord& g : *list) write_grain(w, g);
  }
  w.put(static_cast<std::uint64_t>(p.pairs.size()));
  for (const PairRecord& r : p.pairs) w.put(r.a), w.put(r.b), w.vec(r.hist);
  w.put(static_cast<std::uint64_t>(p.walls.size()));
  for (const WallRecord& r : p.walls) w.put(r.sphere), w.put(r.wall), w.vec(r.hist);
  w.put(static_cast<std::uint64_t>(p.mesh.size()));
  for (const MeshRecord& r : p.mesh) {
    w.put(r.sphere), w.put(r.body);
    for (const MeshContactSlot& s : r.slots) w.vec(s.normal), w.vec(s.tangential);
  }
  return out;
}

void unpack_into(const std::string& in, Parcel& p) {
  Reader r(in);
  if (r.done()) return;
  for (auto* list : {&p.owned, &p.ghosts}) {
    const auto n = r.get<std::uint64_t>();
    for (std::uint64_t k = 0; k < n; ++k) list->push_back(read_grain(r));
  }
  for (auto n = r.get<std::uint64_t>(); n > 0; --n) {
    PairRecord rec;
    rec.a = r.get<std::uint32_t>();
    rec.b = r.get<std::uint32_t>();
    rec.hist = r.vec();
    p.pairs.push_back(rec);
  }
  for (auto n = r.get<std::uint64_t>(); n > 0; --n) {
    WallRecord rec;
    rec.sphere = r.get<std::uint32_t>();
    rec.wall = r.get<std::uint16_t>();
    rec.hist = r.vec();
    p.walls.push_back(rec);
  }
  for (auto n = r.get<std::uint64_t>(); n > 0; --n) {
    MeshRecord rec;
    rec.sphere = r.get<std::uint32_t>();
    rec.body = r.get<std::uint16_t>();
    for (MeshContactSlot& s : rec.slots) s.normal = r.vec(), s.tangential = r.vec();
    p.mesh.push_back(rec);
  }
  if (!r.done()) throw Error("domain decomposition: a message between ranks has bytes left over");
}

double bound_radius(const DemState& st, std::size_t b) {
  double r = 0;
  for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) {
    const std::uint32_t s = st.body_first_sphere[b] + k;
    r = std::max(r, st.sphere_offset[s].norm() + st.sphere_radius[s]);
  }
  return r;
}

// The same from a grain's record.
double bound_radius(const GrainRecord& g) {
  double r = 0;
  for (const auto& s : g.spheres) r = std::max(r, s.offset.norm() + s.radius);
  return r;
}

// A state without grains with `like`'s time, step, next ids, generator and coupled poses.
DemState clock_of(const DemState& like) {
  DemState st;
  st.time = like.time;
  st.step = like.step;
  st.next_body_id = like.next_body_id;
  st.next_sphere_id = like.next_sphere_id;
  st.rng_state = like.rng_state;
  st.coupled_kinematics = like.coupled_kinematics;
  st.coupled_time = like.coupled_time;
  return st;
}

// A state without grains holding what every rank's share of `whole` takes from it: time, step,
// ids, generator, coupled poses, and its list's build time, poses and count.
DemState state_header(const DemState& whole) {
  DemState h = clock_of(whole);
  auto& nl = h.neighbours;
  nl.valid = whole.neighbours.valid;
  nl.pair_start.assign(1, 0), nl.wall_start.assign(1, 0), nl.mesh_start.assign(1, 0);
  nl.mesh_build_time = whole.neighbours.mesh_build_time;
  nl.mesh_kinematics_at_build = whole.neighbours.mesh_kinematics_at_build;
  nl.builds = whole.neighbours.builds;
  return h;
}

// Each pair (i, j) of st's list (sphere indices, i < j) with its history: visit(i, j, hist);
// with live_only, the pairs in contact (a non-zero history) alone.
template <class Visit>
void each_pair(const DemState& st, bool live_only, Visit visit) {
  const auto& nl = st.neighbours;
  if (!nl.valid) return;
  for (std::size_t i = 0; i + 1 < nl.pair_start.size(); ++i) {
    for (std::uint32_t p = nl.pair_start[i]; p < nl.pair_start[i + 1]; ++p) {
      const Vec3& h = nl.pair_history[p].tangential;
      if (live_only && h.isZero(0.0)) continue;
      visit(i, nl.pair_j[p], h);
    }
  }
}

// The histories of st's list that keep(i, j) selects, by sphere id.
template <class Keep>
void pairs_of(const DemState& st, bool live_only, Keep keep, std::vector<PairRecord>& out) {
  each_pair(st, live_only, [&](std::size_t i, std::uint32_t j, const Vec3& h) {
    if (keep(i, j)) out.push_back({st.sphere_id[i], st.sphere_id[j], h});
  });
}

void walls_and_mesh_of(const DemState& st, std::size_t i, bool live_only, std::vector<WallRecord>& walls,
                       std::vector<MeshRecord>& mesh) {
  const auto& nl = st.neighbours;
  if (!nl.valid) return;
  for (std::uint32_t p = nl.wall_start[i]; p < nl.wall_start[i + 1]; ++p) {
    const Vec3& h = nl.wall_history[p].tangential;
    if (!live_only || !h.isZero(0.0)) walls.push_back({st.sphere_id[i], nl.wall_index[p], h});
  }
  if (nl.mesh_start.size() != st.sphere_count() + 1) return;
  for (std::uint32_t p = nl.mesh_start[i]; p < nl.mesh_start[i + 1]; ++p) {
    const MeshContactSlot* slot = &nl.mesh_slots[std::size_t(p) * kMeshSlots];
    if (live_only && slot[0].normal.isZero(0.0)) continue;
    MeshRecord rec;
    rec.sphere = st.sphere_id[i];
    rec.body = nl.mesh_body[p];
    std::copy(slot, slot + kMeshSlots, rec.slots.begin());
    mesh.push_back(rec);
  }
}

// Appends grain g (with its spheres and their build positions) to st.
void append_grain(DemState& st, const GrainRecord& g) {
  st.body_x.push_back(g.x);
  st.body_v.push_back(g.v);
  st.body_w.push_back(g.w);
  st.body_q.push_back(g.q);
  st.body_force.push_back(g.force);
  st.body_torque.push_back(g.torque);
  st.body_mass.push_back(g.mass);
  st.body_inertia.push_back(g.inertia);
  st.body_first_sphere.push_back(static_cast<std::uint32_t>(st.sphere_x.size()));
  st.body_sphere_count.push_back(static_cast<std::uint32_t>(g.spheres.size()));
  st.body_shape.push_back(g.shape);
  st.body_scale.push_back(g.scale);
  st.body_id.push_back(g.id);
  st.neighbours.moving_at_build.push_back(g.moving < 0 ? 0 : static_cast<std::uint8_t>(g.moving));
  for (const auto& s : g.spheres) {
    st.sphere_x.push_back(s.x);
    st.sphere_offset.push_back(s.offset);
    st.sphere_radius.push_back(s.radius);
    st.sphere_body.push_back(static_cast<std::uint32_t>(st.body_x.size() - 1));
    st.sphere_material.push_back(s.material);
    st.sphere_id.push_back(s.id);
    st.neighbours.position_at_build.push_back(s.at_build);
  }
}

void attach_histories(DemState& st, const DemState& like, std::vector<PairRecord> pairs, std::vector<WallRecord> walls,
                      std::vector<MeshRecord> mesh, bool valid, std::size_t mesh_bodies);

// A state of `owned` then `ghosts` (each in id order) with the neighbour list the records make
// (rows in index order, valid when `valid`); the rest (time, ids, coupled poses) from `like`.
DemState assemble(const DemState& like, std::vector<GrainRecord> owned, std::vector<GrainRecord> ghosts,
                  std::vector<PairRecord> pairs, std::vector<WallRecord> walls, std::vector<MeshRecord> mesh,
                  bool valid, std::size_t mesh_bodies) {
  auto by_id = [](const GrainRecord& a, const GrainRecord& b) { return a.id < b.id; };
  std::sort(owned.begin(), owned.end(), by_id);
  std::sort(ghosts.begin(), ghosts.end(), by_id);
  DemState st = clock_of(like);
  bool moving_known = valid;
  for (const auto* list : {&owned, &ghosts}) {
    for (const GrainRecord& g : *list) {
      append_grain(st, g);
      moving_known = moving_known && g.moving >= 0;
    }
  }
  attach_histories(st, like, std::move(pairs), std::move(walls), std::move(mesh), valid, mesh_bodies);
  // The active region's flags of the last build go with the list they were made with.
  if (!moving_known) std::vector<std::uint8_t>().swap(st.neighbours.moving_at_build);
  return st;
}

// The neighbour list of st's grains from history records (by sphere id): rows in index order,
// each pair once (the first record), valid when `valid`; build time, poses and count from `like`.
void attach_histories(DemState& st, const DemState& like, std::vector<PairRecord> pairs, std::vector<WallRecord> walls,
                      std::vector<MeshRecord> mesh, bool valid, std::size_t mesh_bodies) {
  auto& nl = st.neighbours;
  nl.pair_start.clear(), nl.pair_j.clear(), nl.pair_history.clear();
  nl.wall_start.clear(), nl.wall_index.clear(), nl.wall_history.clear();
  nl.mesh_start.clear(), nl.mesh_body.clear(), nl.mesh_slots.clear();
  nl.valid = valid;
  if (!valid) {
    nl.position_at_build.clear();
    return;
  }
  const std::size_t ns = st.sphere_count();
  // Sphere id -> index: a table over the ids' span where it is at most a few times the spheres
  // (a rank's share of a bed numbered as one), else by binary search.
  std::uint32_t lowest = std::numeric_limits<std::uint32_t>::max(), highest = 0;
  for (std::size_t s = 0; s < ns; ++s) lowest = std::min(lowest, st.sphere_id[s]), highest = std::max(highest, st.sphere_id[s]);
  const bool tabled = ns > 0 && static_cast<std::size_t>(highest - lowest) < 16 * ns + 1024;
  std::vector<std::uint32_t> table;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> index;
  if (tabled) {
    table.assign(static_cast<std::size_t>(highest - lowest) + 1, std::numeric_limits<std::uint32_t>::max());
    for (std::size_t s = 0; s < ns; ++s) table[st.sphere_id[s] - lowest] = static_cast<std::uint32_t>(s);
  } else {
    index.resize(ns);
    for (std::size_t s = 0; s < ns; ++s) index[s] = {st.sphere_id[s], static_cast<std::uint32_t>(s)};
    std::sort(index.begin(), index.end());
  }
  auto find = [&](std::uint32_t id) -> long {
    if (tabled) {
      if (id < lowest || id > highest) return -1;
      const std::uint32_t at = table[id - lowest];
      return at == std::numeric_limits<std::uint32_t>::max() ? -1 : static_cast<long>(at);
    }
    auto it = std::lower_bound(index.begin(), index.end(), std::make_pair(id, std::uint32_t{0}));
    return it != index.end() && it->first == id ? static_cast<long>(it->second) : -1;
  };
  struct Row {
    std::uint32_t i, j;
    Vec3 hist;
  };
  std::vector<Row> rows;
  rows.reserve(pairs.size());
  for (const PairRecord& p : pairs) {
    const long a = find(p.a), b = find(p.b);
    if (a < 0 || b < 0 || a == b) continue;
    if (a < b) rows.push_back({static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b), p.hist});
    else rows.push_back({static_cast<std::uint32_t>(b), static_cast<std::uint32_t>(a), -p.hist});
  }
  // Sorted by (i, j); a pair sent twice is kept once (the first, in the records' order).
  std::stable_sort(rows.begin(), rows.end(), [](const Row& x, const Row& y) { return x.i != y.i ? x.i < y.i : x.j < y.j; });
  rows.erase(std::unique(rows.begin(), rows.end(), [](const Row& x, const Row& y) { return x.i == y.i && x.j == y.j; }),
             rows.end());
  nl.pair_start.assign(ns + 1, 0);
  for (const Row& r : rows) ++nl.pair_start[r.i + 1];
  for (std::size_t s = 0; s < ns; ++s) nl.pair_start[s + 1] += nl.pair_start[s];
  nl.pair_j.reserve(rows.size());
  nl.pair_history.reserve(rows.size());
  for (const Row& r : rows) {
    nl.pair_j.push_back(r.j);
    nl.pair_history.push_back(ContactHistory{r.hist});
  }
  // Walls and mesh entries by (sphere index, wall or body).
  struct WallRow {
    std::uint32_t i;
    std::uint16_t w;
    Vec3 hist;
  };
  std::vector<WallRow> wall_rows;
  for (const WallRecord& r : walls) {
    const long i = find(r.sphere);
    if (i >= 0) wall_rows.push_back({static_cast<std::uint32_t>(i), r.wall, r.hist});
  }
  std::stable_sort(wall_rows.begin(), wall_rows.end(),
                   [](const WallRow& x, const WallRow& y) { return x.i != y.i ? x.i < y.i : x.w < y.w; });
  wall_rows.erase(std::unique(wall_rows.begin(), wall_rows.end(),
                              [](const WallRow& x, const WallRow& y) { return x.i == y.i && x.w == y.w; }),
                  wall_rows.end());
  nl.wall_start.assign(ns + 1, 0);
  for (const WallRow& r : wall_rows) {
    ++nl.wall_start[r.i + 1];
    nl.wall_index.push_back(r.w);
    nl.wall_history.push_back(ContactHistory{r.hist});
  }
  for (std::size_t s = 0; s < ns; ++s) nl.wall_start[s + 1] += nl.wall_start[s];
  struct MeshRow {
    std::uint32_t i;
    const MeshRecord* rec;
  };
  std::vector<MeshRow> mesh_rows;
  for (const MeshRecord& r : mesh) {
    const long i = find(r.sphere);
    if (i >= 0) mesh_rows.push_back({static_cast<std::uint32_t>(i), &r});
  }
  std::stable_sort(mesh_rows.begin(), mesh_rows.end(), [](const MeshRow& x, const MeshRow& y) {
    return x.i != y.i ? x.i < y.i : x.rec->body < y.rec->body;
  });
  mesh_rows.erase(std::unique(mesh_rows.begin(), mesh_rows.end(),
                              [](const MeshRow& x, const MeshRow& y) { return x.i == y.i && x.rec->body == y.rec->body; }),
                  mesh_rows.end());
  nl.mesh_start.assign(ns + 1, 0);
  for (const MeshRow& r : mesh_rows) {
    ++nl.mesh_start[r.i + 1];
    nl.mesh_body.push_back(r.rec->body);
    nl.mesh_slots.insert(nl.mesh_slots.end(), r.rec->slots.begin(), r.rec->slots.end());
  }
  for (std::size_t s = 0; s < ns; ++s) nl.mesh_start[s + 1] += nl.mesh_start[s];
  nl.mesh_build_time = like.neighbours.mesh_build_time;
  nl.mesh_kinematics_at_build = like.neighbours.mesh_kinematics_at_build;
  if (nl.mesh_kinematics_at_build.size() != mesh_bodies) nl.mesh_kinematics_at_build.clear();
  nl.builds = like.neighbours.builds;
}

template <class F>
auto timed(double& seconds, F&& f) {
  const auto started = std::chrono::steady_clock::now();
  if constexpr (std::is_void_v<decltype(f())>) {
    f();
    seconds += seconds_since(started);
  } else {
    auto out = f();
    seconds += seconds_since(started);
    return out;
  }
}

}  // namespace domain_detail

using namespace domain_detail;

DistributedWorld::DistributedWorld(const Ranks& ranks, DemModel model, const DemState& whole, DistributedOptions options,
                                   WholeState held)
    : ranks_(ranks), options_(options), world_(std::move(model)) {
  const DemModel& m = world_.model();
  if (options_.rebalance_every < 1 || !(options_.imbalance >= 0)) throw Error("domain decomposition: bad rebalance options");
  skin_ = m.settings.skin;
  const int nr = ranks_.size(), me = ranks_.rank();
  const bool scatter = held == WholeState::on_rank0 && nr > 1;
  const bool holder = !scatter || ranks_.root();
  const std::size_t nb = holder ? whole.body_count() : 0;
  // The extent and the largest grain, and (scattered) the state's header for the others.
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
  if (nb > 0) {
    lo = hi = whole.body_x[0];
    for (const Vec3& x : whole.body_x) lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
  }
  for (std::size_t b = 0; b < nb; ++b) max_bound_ = std::max(max_bound_, bound_radius(whole, b));
  DemState header;
  const DemState* like = &whole;
  if (scatter) {
    std::string shared;
    if (holder) {
      header = state_header(whole);
      Writer w(shared);
      w.vec(lo), w.vec(hi), w.put(max_bound_);
      shared += serialize_state(header);
    }
    timed(counters_.exchange_seconds, [&] { ranks_.broadcast(shared); });
    Reader r(shared);
    lo = r.vec(), hi = r.vec(), max_bound_ = r.get<double>();
    if (!holder) header = deserialize_state(shared.substr(sizeof(double) * 7), "the state's header from rank 0");
    like = &header;
  }
  // Bricks: the grains dealt out among the ranks (each counts its share, the sums cut them: the
  // same integer sums, so the same bricks, however the shares are dealt).
  const std::vector<std::int64_t> work = owned_work(whole, nb);
  std::vector<Vec3> share_x;
  std::vector<std::int64_t> share_work;
  const std::size_t first = scatter ? 0 : static_cast<std::size_t>(me), stride = scatter ? 1 : static_cast<std::size_t>(nr);
  for (std::size_t b = first; b < nb; b += stride) {
    share_x.push_back(whole.body_x[b]);
    share_work.push_back(work[b]);
  }
  tree_ = timed(counters_.exchange_seconds, [&] {
    return BrickTree::cut(nr, share_x, share_work, lo, hi, [&](std::vector<std::int64_t>& v) { ranks_.sum(v); });
  });
  // Each rank's grains and ghosts: made here from the whole state, or (scattered) made by rank 0
  // for every rank in one pass and sent.
  Parcel mine;
  if (!scatter) {
    mine = std::move(parcels_of(whole, me, false).front());
  } else {
    std::vector<std::string> out(static_cast<std::size_t>(nr));
    if (holder) {
      std::vector<Parcel> all = parcels_of(whole, me, true);
      for (int r = 1; r < nr; ++r) {
        out[static_cast<std::size_t>(r)] = pack(all[static_cast<std::size_t>(r)]);
        Parcel().owned.swap(all[static_cast<std::size_t>(r)].owned);
        all[static_cast<std::size_t>(r)] = Parcel();
      }
      mine = std::move(all.front());
    }
    std::vector<std::string> in = timed(counters_.exchange_seconds, [&] { return ranks_.exchange(out); });
    out.clear();
    if (!holder) unpack_into(in[0], mine);
  }
  // The ghost lists both ways, from this rank's grains alone.
  send_ids_.assign(static_cast<std::size_t>(nr), {});
  recv_ids_.assign(static_cast<std::size_t>(nr), {});
  std::vector<int> near;
  for (const GrainRecord& g : mine.owned) {
    tree_.ranks_within(g.x, bound_radius(g) + max_bound_ + skin_, me, near);
    for (int r : near) send_ids_[static_cast<std::size_t>(r)].push_back(g.id);
  }
  for (const GrainRecord& g : mine.ghosts) recv_ids_[static_cast<std::size_t>(tree_.owner(g.x))].push_back(g.id);
  for (auto* ids : {&send_ids_, &recv_ids_}) {
    for (auto& list : *ids) std::sort(list.begin(), list.end());
  }
  const std::size_t owned = mine.owned.size();
  DemState local = assemble(*like, std::move(mine.owned), std::move(mine.ghosts), std::move(mine.pairs),
                            std::move(mine.walls), std::move(mine.mesh), like->neighbours.valid, m.mesh_bodies.size());
  world_.set_subdomain(this, std::move(local), owned);
  maps_stale_ = true;
}

std::vector<Parcel> DistributedWorld::parcels_of(const DemState& whole, int only, bool every_rank) const {
  const int nr = ranks_.size();
  const std::size_t nb = whole.body_count();
  std::vector<Parcel> out(every_rank ? static_cast<std::size_t>(nr) : 1);
  auto parcel = [&](int r) -> Parcel* {
    if (every_rank) return &out[static_cast<std::size_t>(r)];
    return r == only ? &out.front() : nullptr;
  };
  // The ranks that hold each grain (its owner first, then those that hold it as a ghost).
  std::vector<std::uint32_t> held_start(nb + 1, 0);
  std::vector<int> held_by, near;
  std::vector<std::uint32_t> sphere_grain(whole.sphere_count());
  for (std::size_t b = 0; b < nb; ++b) {
    const Vec3& x = whole.body_x[b];
    const int owner = tree_.owner(x);
    tree_.ranks_within(x, bound_radius(whole, b) + max_bound_ + skin_, owner, near);
    held_by.push_back(owner);
    held_by.insert(held_by.end(), near.begin(), near.end());
    held_start[b + 1] = static_cast<std::uint32_t>(held_by.size());
    for (std::uint32_t k = 0; k < whole.body_sphere_count[b]; ++k) {
      sphere_grain[whole.body_first_sphere[b] + k] = static_cast<std::uint32_t>(b);
    }
    bool wanted = false;
    for (std::uint32_t h = held_start[b]; h < held_start[b + 1]; ++h) wanted = wanted || parcel(held_by[h]) != nullptr;
    if (!wanted) continue;
    const GrainRecord g = grain_of(whole, b);
    if (Parcel* p = parcel(owner)) {
      p->owned.push_back(g);
      for (std::uint32_t k = 0; k < whole.body_sphere_count[b]; ++k) {
        walls_and_mesh_of(whole, whole.body_first_sphere[b] + k, false, p->walls, p->mesh);
      }
    }
    for (int r : near) {
      if (Parcel* p = parcel(r)) p->ghosts.push_back(g);
    }
  }
  // Each pair's history to every rank that holds both of its grains.
  each_pair(whole, false, [&](std::size_t i, std::uint32_t j, const Vec3& h) {
    const std::uint32_t bi = sphere_grain[i], bj = sphere_grain[j];
    for (std::uint32_t a = held_start[bi]; a < held_start[bi + 1]; ++a) {
      Parcel* p = parcel(held_by[a]);
      if (!p) continue;
      bool both = false;
      for (std::uint32_t c = held_start[bj]; c < held_start[bj + 1] && !both; ++c) both = held_by[c] == held_by[a];
      if (both) p->pairs.push_back({whole.sphere_id[i], whole.sphere_id[j], h});
    }
  });
  return out;
}

std::vector<std::int64_t> DistributedWorld::owned_work(const DemState& st, std::size_t owned) const {
  // A grain's integration counts two, a listed contact one, a mesh entry four (its triangle
  // tests). A frozen grain costs only its place in the rebuilds (one), and a contact between two
  // frozen grains nothing (the force pass skips it): the bricks follow the active region.
  std::vector<std::int64_t> work(owned, 2);
  for (std::size_t b = 0; b < owned; ++b) work[b] = world_.grain_frozen(b) ? 1 : 2;
  const auto& nl = st.neighbours;
  if (!nl.valid || nl.pair_start.size() != st.sphere_count() + 1) return work;
  for (std::size_t i = 0; i < st.sphere_count(); ++i) {
    const std::uint32_t bi = st.sphere_body[i];
    const bool frozen_i = world_.grain_frozen(bi);
    std::int64_t here = nl.wall_start.size() == nl.pair_start.size() ? nl.wall_start[i + 1] - nl.wall_start[i] : 0;
    if (nl.mesh_start.size() == nl.pair_start.size()) here += 4 * (nl.mesh_start[i + 1] - nl.mesh_start[i]);
    if (bi < owned && !frozen_i) work[bi] += here;
    for (std::uint32_t p = nl.pair_start[i]; p < nl.pair_start[i + 1]; ++p) {
      const std::uint32_t bj = st.sphere_body[nl.pair_j[p]];
      if (frozen_i && world_.grain_frozen(bj)) continue;
      if (bi < owned) ++work[bi];
      if (bj < owned) ++work[bj];
    }
  }
  return work;
}

void DistributedWorld::recut(const DemState& st, std::size_t owned) {
  // The grains' extent over every rank, then the cuts by the work measured now.
  std::string box;
  Writer w(box);
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::max()), hi = -lo;
  for (std::size_t b = 0; b < owned; ++b) lo = lo.cwiseMin(st.body_x[b]), hi = hi.cwiseMax(st.body_x[b]);
  w.vec(lo), w.vec(hi);
  for (const std::string& piece : ranks_.all_gather(box)) {
    Reader r(piece);
    const Vec3 l = r.vec(), h = r.vec();
    lo = lo.cwiseMin(l), hi = hi.cwiseMax(h);
  }
  if (!(hi.array() >= lo.array()).all()) return;  // no grains anywhere
  const std::vector<std::int64_t> work = owned_work(st, owned);
  tree_ = BrickTree::cut(ranks_.size(), std::span<const Vec3>(st.body_x.data(), owned), work, lo, hi,
                         [&](std::vector<std::int64_t>& v) { ranks_.sum(v); });
  ++counters_.rebalances;
}

unsigned DistributedWorld::any(unsigned mine) {
  return timed(counters_.exchange_seconds, [&] { return ranks_.any_bits(mine); });
}

std::size_t DistributedWorld::migrate(DemState& st, std::size_t owned) {
  const auto started = std::chrono::steady_clock::now();
  const int nr = ranks_.size(), me = ranks_.rank();
  ++counters_.migrations;
  if (++agreed_rebuilds_ % options_.rebalance_every == 0 && nr > 1) {
    // The busiest rank's work against the mean, by the lists of the rebuild before.
    std::vector<std::int64_t> per_rank(static_cast<std::size_t>(nr), 0);
    for (std::int64_t w : owned_work(st, owned)) per_rank[static_cast<std::size_t>(me)] += w;
    ranks_.sum(per_rank);
    std::int64_t total = 0, busiest = 0;
    for (std::int64_t w : per_rank) total += w, busiest = std::max(busiest, w);
    if (total > 0 && static_cast<double>(busiest) > (1 + options_.imbalance) * static_cast<double>(total) / nr) {
      recut(st, owned);
    }
  }
  // Grains that stay are kept where they are (no copy through a message); those that leave,
  // every ghost copy, and the histories another rank needs travel.
  std::vector<Parcel> out(static_cast<std::size_t>(nr));
  std::vector<int> dest_of_body(st.body_count()), near;
  for (std::size_t b = 0; b < st.body_count(); ++b) dest_of_body[b] = tree_.owner(st.body_x[b]);
  Parcel kept;  // this rank's own histories of the grains it keeps
  kept.pairs.reserve(st.neighbours.pair_j.size());
  for (std::size_t b = 0; b < owned; ++b) {
    const int dest = dest_of_body[b];
    tree_.ranks_within(st.body_x[b], bound_radius(st, b) + max_bound_ + skin_, dest, near);
    if (dest == me && near.empty()) {
      for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) {
        walls_and_mesh_of(st, st.body_first_sphere[b] + k, true, kept.walls, kept.mesh);
      }
      continue;
    }
    const GrainRecord g = grain_of(st, b);
    // A grain that leaves may stay here as a ghost of its new owner's.
    for (int r : near) (r == me ? kept : out[static_cast<std::size_t>(r)]).ghosts.push_back(g);
    Parcel& to = dest == me ? kept : out[static_cast<std::size_t>(dest)];
    for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) {
      walls_and_mesh_of(st, st.body_first_sphere[b] + k, true, to.walls, to.mesh);
    }
    if (dest != me) {
      out[static_cast<std::size_t>(dest)].owned.push_back(g);
      ++counters_.grains_moved;
    }
  }
  // A live pair's history goes with both spheres, from the rank owning the one with the lower id.
  const std::size_t owned_spheres = owned == st.body_count() ? st.sphere_count() : st.body_first_sphere[owned];
  each_pair(st, true, [&](std::size_t i, std::uint32_t j, const Vec3& h) {
    const std::size_t lower = st.sphere_id[i] < st.sphere_id[j] ? i : j;
    if (lower >= owned_spheres) return;
    const PairRecord rec{st.sphere_id[i], st.sphere_id[j], h};
    const int da = dest_of_body[st.sphere_body[i]], db = dest_of_body[st.sphere_body[j]];
    if (da == me || db == me) kept.pairs.push_back(rec);
    if (da != me) out[static_cast<std::size_t>(da)].pairs.push_back(rec);
    if (db != me && db != da) out[static_cast<std::size_t>(db)].pairs.push_back(rec);
  });
  std::vector<std::string> messages(static_cast<std::size_t>(nr));
  for (int r = 0; r < nr; ++r) {
    if (r != me) messages[static_cast<std::size_t>(r)] = pack(out[static_cast<std::size_t>(r)]);
  }
  out.clear();
  const std::vector<std::string> in = ranks_.exchange(messages);
  messages.clear();
  Parcel got;
  for (int r = 0; r < nr; ++r) {
    if (r != me) unpack_into(in[static_cast<std::size_t>(r)], got);  // rank order
  }
  // The grains kept, in their order, compacted in place; then those received (owned, then
  // ghosts, each in id order).
  std::size_t nb = 0, ns = 0;
  auto& nl = st.neighbours;
  const bool built = nl.position_at_build.size() == st.sphere_count();
  for (std::size_t b = 0; b < owned; ++b) {
    if (dest_of_body[b] != me) continue;
    st.body_x[nb] = st.body_x[b], st.body_v[nb] = st.body_v[b], st.body_w[nb] = st.body_w[b];
    st.body_q[nb] = st.body_q[b];
    st.body_force[nb] = st.body_force[b], st.body_torque[nb] = st.body_torque[b];
    st.body_mass[nb] = st.body_mass[b], st.body_inertia[nb] = st.body_inertia[b];
    st.body_shape[nb] = st.body_shape[b], st.body_scale[nb] = st.body_scale[b], st.body_id[nb] = st.body_id[b];
    const std::uint32_t first = st.body_first_sphere[b], count = st.body_sphere_count[b];
    st.body_first_sphere[nb] = static_cast<std::uint32_t>(ns);
    st.body_sphere_count[nb] = count;
    for (std::uint32_t k = 0; k < count; ++k, ++ns) {
      const std::uint32_t s = first + k;
      st.sphere_x[ns] = st.sphere_x[s], st.sphere_offset[ns] = st.sphere_offset[s];
      st.sphere_radius[ns] = st.sphere_radius[s], st.sphere_material[ns] = st.sphere_material[s];
      st.sphere_id[ns] = st.sphere_id[s];
      st.sphere_body[ns] = static_cast<std::uint32_t>(nb);
      if (built) nl.position_at_build[ns] = nl.position_at_build[s];
    }
    ++nb;
  }
  auto shrink = [](auto& v, std::size_t n) { v.resize(n); };
  for (auto* v : {&st.body_x, &st.body_v, &st.body_w, &st.body_inertia}) shrink(*v, nb);
  shrink(st.body_force, nb), shrink(st.body_torque, nb), shrink(st.body_q, nb), shrink(st.body_mass, nb);
  shrink(st.body_shape, nb), shrink(st.body_scale, nb), shrink(st.body_id, nb);
  shrink(st.body_first_sphere, nb), shrink(st.body_sphere_count, nb);
  for (auto* v : {&st.sphere_x, &st.sphere_offset}) shrink(*v, ns);
  shrink(st.sphere_radius, ns), shrink(st.sphere_material, ns), shrink(st.sphere_id, ns), shrink(st.sphere_body, ns);
  nl.position_at_build.resize(built ? ns : 0);
  if (!built) nl.position_at_build.assign(st.sphere_x.begin(), st.sphere_x.end());
  got.ghosts.insert(got.ghosts.end(), kept.ghosts.begin(), kept.ghosts.end());
  auto by_id = [](const GrainRecord& a, const GrainRecord& b) { return a.id < b.id; };
  std::sort(got.owned.begin(), got.owned.end(), by_id);
  std::sort(got.ghosts.begin(), got.ghosts.end(), by_id);
  for (const GrainRecord& g : got.owned) append_grain(st, g);
  const std::size_t now_owned = st.body_count();
  for (const GrainRecord& g : got.ghosts) append_grain(st, g);
  // The ghost lists both ways: each grain's owner sends its ghosts (by the rule above).
  send_ids_.assign(static_cast<std::size_t>(nr), {});
  for (std::size_t b = 0; b < now_owned; ++b) {
    tree_.ranks_within(st.body_x[b], bound_radius(st, b) + max_bound_ + skin_, me, near);
    for (int r : near) send_ids_[static_cast<std::size_t>(r)].push_back(st.body_id[b]);
  }
  recv_ids_.assign(static_cast<std::size_t>(nr), {});
  for (const GrainRecord& g : got.ghosts) recv_ids_[static_cast<std::size_t>(tree_.owner(g.x))].push_back(g.id);
  for (auto* ids : {&send_ids_, &recv_ids_}) {
    for (auto& list : *ids) std::sort(list.begin(), list.end());
  }
  {
    // Each rank's ghost list from this one must be what this one sends (a mismatch would pair
    // the next step's messages wrongly): checked at every migration, one small exchange.
    std::vector<std::string> counts(static_cast<std::size_t>(nr));
    for (int r = 0; r < nr; ++r) {
      const std::uint64_t n = send_ids_[static_cast<std::size_t>(r)].size();
      counts[static_cast<std::size_t>(r)].assign(reinterpret_cast<const char*>(&n), sizeof(n));
    }
    const std::vector<std::string> expected = ranks_.exchange(counts);
    for (int r = 0; r < nr; ++r) {
      std::uint64_t n = 0;
      std::memcpy(&n, expected[static_cast<std::size_t>(r)].data(), sizeof(n));
      if (n != recv_ids_[static_cast<std::size_t>(r)].size()) {
        throw std::logic_error(fmt::format("domain decomposition: rank {} sends {} ghosts to rank {}, which expects {}", r,
                                           n, me, recv_ids_[static_cast<std::size_t>(r)].size()));
      }
    }
  }
  // Histories: this rank's first (in its list's order), then the received ones, rank order.
  kept.pairs.insert(kept.pairs.end(), got.pairs.begin(), got.pairs.end());
  kept.walls.insert(kept.walls.end(), got.walls.begin(), got.walls.end());
  kept.mesh.insert(kept.mesh.end(), got.mesh.begin(), got.mesh.end());
  // The rebuild that follows marks the moving grains again.
  std::vector<std::uint8_t>().swap(st.neighbours.moving_at_build);
  attach_histories(st, st, std::move(kept.pairs), std::move(kept.walls), std::move(kept.mesh), true,
                   world_.model().mesh_bodies.size());
  maps_stale_ = true;
  counters_.exchange_seconds += seconds_since(started);
  counters_.migration_seconds += seconds_since(started);
  return now_owned;
}

std::size_t DistributedWorld::ghost_bytes(const DemState& st, std::size_t b) {
  return sizeof(double) * (13 + 3 * st.body_sphere_count[b]);
}

void DistributedWorld::map_ghosts(const DemState& st) {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> index(st.body_count());
  for (std::size_t b = 0; b < st.body_count(); ++b) index[b] = {st.body_id[b], static_cast<std::uint32_t>(b)};
  std::sort(index.begin(), index.end());
  auto map = [&](const std::vector<std::vector<std::uint32_t>>& ids, std::vector<std::vector<std::uint32_t>>& to) {
    to.assign(ids.size(), {});
    for (std::size_t r = 0; r < ids.size(); ++r) {
      auto it = index.begin();
      for (std::uint32_t id : ids[r]) {
        it = std::lower_bound(it, index.end(), std::make_pair(id, std::uint32_t{0}));
        if (it == index.end() || it->first != id) throw Error(fmt::format("domain decomposition: grain id {} is not on this rank", id));
        to[r].push_back(it->second);
      }
    }
  };
  map(send_ids_, send_index_);
  map(recv_ids_, recv_index_);
  recv_bytes_.assign(recv_index_.size(), 0);
  for (std::size_t r = 0; r < recv_index_.size(); ++r) {
    for (std::uint32_t b : recv_index_[r]) recv_bytes_[r] += ghost_bytes(st, b);
  }
  mapped_builds_ = st.neighbours.builds;
  maps_stale_ = false;
}

void DistributedWorld::refresh_ghosts(DemState& st, std::size_t /*owned*/) {
  const auto started = std::chrono::steady_clock::now();
  if (maps_stale_ || mapped_builds_ != st.neighbours.builds) map_ghosts(st);
  const std::size_t nr = send_index_.size();
  // A frozen grain keeps its place and velocities, and its owner and every rank holding it as a
  // ghost agree that it is frozen (the same build positions, velocities and body poses decide
  // it): while it rests it is not sent. Each message starts with its grain count, which the
  // receiver checks against the ghosts it expects.
  std::vector<std::size_t> expected = recv_bytes_;
  std::vector<std::uint64_t> expected_grains(nr, 0);
  for (std::size_t r = 0; r < nr; ++r) {
    expected_grains[r] = recv_index_[r].size();
    for (std::uint32_t b : recv_index_[r]) {
      if (world_.grain_frozen(b)) expected[r] -= ghost_bytes(st, b), --expected_grains[r];
    }
    if (!recv_index_[r].empty()) expected[r] += sizeof(std::uint64_t);
  }
  std::vector<std::string> out(nr);
  for (std::size_t r = 0; r < nr; ++r) {
    if (send_index_[r].empty()) continue;
    std::string& m = out[r];
    Writer w(m);
    std::uint64_t sending = 0;
    for (std::uint32_t b : send_index_[r]) sending += world_.grain_frozen(b) ? 0 : 1;
    counters_.frozen_unsent += static_cast<std::int64_t>(send_index_[r].size() - sending);
    w.put(sending);
    for (std::uint32_t b : send_index_[r]) {
      if (world_.grain_frozen(b)) continue;
      w.vec(st.body_x[b]), w.vec(st.body_v[b]), w.vec(st.body_w[b]);
      w.put(st.body_q[b].x()), w.put(st.body_q[b].y()), w.put(st.body_q[b].z()), w.put(st.body_q[b].w());
      for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) w.vec(st.sphere_x[st.body_first_sphere[b] + k]);
    }
  }
  const std::vector<std::string> in = ranks_.exchange(out, &expected);
  for (std::size_t r = 0; r < nr; ++r) {
    if (static_cast<int>(r) == ranks_.rank() || recv_index_[r].empty()) continue;
    Reader rd(in[r]);
    if (const auto sent = rd.get<std::uint64_t>(); sent != expected_grains[r]) {
      throw Error(fmt::format("domain decomposition: rank {} sent {} of its grains as ghosts, and rank {} expected "
                              "{} (the ranks disagree on which grains are frozen)",
                              r, sent, ranks_.rank(), expected_grains[r]));
    }
    for (std::uint32_t b : recv_index_[r]) {
      if (world_.grain_frozen(b)) continue;
      st.body_x[b] = rd.vec();
      st.body_v[b] = rd.vec();
      st.body_w[b] = rd.vec();
      const double qx = rd.get<double>(), qy = rd.get<double>(), qz = rd.get<double>(), qw = rd.get<double>();
      st.body_q[b] = Quat(qw, qx, qy, qz);
      for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) st.sphere_x[st.body_first_sphere[b] + k] = rd.vec();
    }
    if (!rd.done()) throw Error("domain decomposition: a ghost message does not match the ghost list");
  }
  ++counters_.ghost_updates;
  counters_.exchange_seconds += seconds_since(started);
}

void DistributedWorld::sum_body_loads(std::vector<BodyLoadAccumulator>& loads) {
  const auto started = std::chrono::steady_clock::now();
  std::vector<double> mine;
  for (const BodyLoadAccumulator& a : loads) a.append_sums(mine);
  std::string bytes(reinterpret_cast<const char*>(mine.data()), mine.size() * sizeof(double));
  const std::vector<std::string> all = ranks_.all_gather(bytes);
  for (BodyLoadAccumulator& a : loads) a.reset(a.pose());
  for (const std::string& piece : all) {  // rank order: the same sums on every rank
    std::vector<double> values(piece.size() / sizeof(double));
    std::memcpy(values.data(), piece.data(), values.size() * sizeof(double));
    std::size_t at = 0;
    for (BodyLoadAccumulator& a : loads) a.add_sums(values, at);
  }
  counters_.exchange_seconds += seconds_since(started);
}

std::string DistributedWorld::first_error(const std::string& mine) {
  const std::vector<std::string> all = ranks_.all_gather(mine);
  for (std::size_t r = 0; r < all.size(); ++r) {
    if (!all[r].empty()) return ranks_.size() > 1 ? fmt::format("{} (on rank {} of {})", all[r], r, all.size()) : all[r];
  }
  return {};
}

DemStats DistributedWorld::stats() const {
  const DemStats s = world_.stats();
  const double n = static_cast<double>(world_.owned_bodies());
  std::string bytes;
  Writer w(bytes);
  for (std::int64_t v : {s.contacts, s.wall_contacts, s.neighbour_pairs, s.mesh_contacts, s.frozen_grains,
                         static_cast<std::int64_t>(world_.owned_bodies())}) {
    w.put(v);
  }
  for (double v : {s.kinetic_energy, s.translational_ke, s.rms_speed * s.rms_speed * n, s.max_speed, s.max_overlap_ratio}) w.put(v);
  DemStats all;
  double v2 = 0;
  std::int64_t grains = 0;
  for (const std::string& piece : ranks_.all_gather(bytes)) {
    Reader r(piece);
    all.contacts += r.get<std::int64_t>();
    all.wall_contacts += r.get<std::int64_t>();
    all.neighbour_pairs += r.get<std::int64_t>();
    all.mesh_contacts += r.get<std::int64_t>();
    all.frozen_grains += r.get<std::int64_t>();
    grains += r.get<std::int64_t>();
    all.kinetic_energy += r.get<double>();
    all.translational_ke += r.get<double>();
    v2 += r.get<double>();
    all.max_speed = std::max(all.max_speed, r.get<double>());
    all.max_overlap_ratio = std::max(all.max_overlap_ratio, r.get<double>());
  }
  all.rms_speed = grains > 0 ? std::sqrt(v2 / static_cast<double>(grains)) : 0;
  return all;
}

std::int64_t DistributedWorld::grain_count() const {
  std::vector<std::int64_t> n{static_cast<std::int64_t>(world_.owned_bodies())};
  ranks_.sum(n);
  return n[0];
}

std::int64_t DistributedWorld::sphere_count() const {
  std::vector<std::int64_t> n{static_cast<std::int64_t>(world_.owned_spheres())};
  ranks_.sum(n);
  return n[0];
}

DemState DistributedWorld::gathered_state() const {
  const DemState& st = world_.state();
  const std::size_t owned = world_.owned_bodies(), ns = world_.owned_spheres();
  Parcel mine;
  for (std::size_t b = 0; b < owned; ++b) mine.owned.push_back(grain_of(st, b));
  const bool valid = st.neighbours.valid;
  if (valid) {
    // Every pair once: by the rank owning the sphere with the lower id (as the statistics count).
    pairs_of(st, false, [&](std::size_t i, std::uint32_t j) {
      return i < ns && (j < ns || st.sphere_id[i] < st.sphere_id[j]);
    }, mine.pairs);
    for (std::size_t s = 0; s < ns; ++s) walls_and_mesh_of(st, s, false, mine.walls, mine.mesh);
  }
  const std::vector<std::string> pieces = ranks_.gather(pack(mine));
  if (!ranks_.root()) return {};
  Parcel all;
  for (const std::string& piece : pieces) unpack_into(piece, all);
  return assemble(st, std::move(all.owned), {}, std::move(all.pairs), std::move(all.walls), std::move(all.mesh), valid,
                  world_.model().mesh_bodies.size());
}

}  // namespace helica
