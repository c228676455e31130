// The DemWorld's neighbour list: bodies reordered by cell, the sphere-pair, wall and mesh entries
// found again (with carried histories), and the scratch and force chunks derived from the list.
#include "dem/world.hpp"

#include <algorithm>
#include <chrono>
#include <functional>
#include <limits>
#include <memory>
#include <new>
#include <numeric>
#include <omp.h>

#include "core/huge_pages.hpp"
#include "core/wall_clock.hpp"

namespace helica {

namespace {

// Force chunks per thread (with more than one thread), each thread running a contiguous run of
// them. With one chunk per thread on the 50k bed, the upper chunk ran ~25 % slower than the
// lower whenever the two ran at once, on either thread (2-3 % apart one after the other; the
// cause is not known); with two per thread each thread's run took its serial time and the
// 2-thread step was 1.165x faster, with 3 about the same, 4 1.14x, 8 1.05x, 16 0.99x
// (spill sums).
constexpr std::size_t kForceChunksPerThread = 2;

// Runs body(t, first, last) on each thread t of a team of `team`, [first, last) its contiguous
// part of [0, n); returns the number of parts (the threads OpenMP gave), which the caller joins
// in order so that the result is the one-thread result.
// With `work` (n + 1 running sums of a per-item cost), the parts are of equal cost instead of
// equal length.
template <class Body>
long for_thread_ranges(int team, long n, Body&& body, const std::vector<double>* work = nullptr) {
  long ranges = 1;
  auto bound = [&](long t, long nt) -> long {
    if (work == nullptr || t == 0 || t == nt) return n * t / nt;
    const double target = work->back() * static_cast<double>(t) / static_cast<double>(nt);
    return static_cast<long>(std::lower_bound(work->begin(), work->end(), target) - work->begin());
  };
#pragma omp parallel num_threads(team) if (team > 1)
  {
    const long nt = omp_get_num_threads(), t = omp_get_thread_num();
#pragma omp single
    ranges = nt;
    body(t, bound(t, nt), bound(t + 1, nt));
  }
  return ranges;
}

// Empties a rebuild's working array: its storage stays for the next rebuild when `keep`
// (DemWorld::keep_rebuild_buffers: grains frozen, or a small bed), else it is freed (the
// rebuild's memory peak).
template <class V>
void empty_array(V& v, bool keep) {
  if (keep) {
    v.clear();
  } else {
    V().swap(v);
  }
}

// v[n] becomes the old v[new_to_old[n]], in place by following the permutation's cycles: no
// second copy of the array (the rebuild's peak memory) and no fresh pages to fault in.
template <class V>
void permute(V& v, const std::vector<std::uint32_t>& new_to_old, std::vector<bool>& done) {
  done.assign(v.size(), false);
  for (std::size_t start = 0; start < v.size(); ++start) {
    if (done[start]) continue;
    typename V::value_type first = std::move(v[start]);
    std::size_t k = start;
    for (;;) {
      done[k] = true;
      const std::size_t from = new_to_old[k];
      if (from == start) break;
      v[k] = std::move(v[from]);
      k = from;
    }
    v[k] = std::move(first);
  }
}

// v[n] becomes the old v[new_to_old[n]] by a gather into `scratch` (room for v) and a copy back,
// both split over the team: reads and writes stream. On arrays beyond the caches a cycle walk
// jumps: a bed's grains keep shifting along the cell order as others change cells, so most
// cycles step hundreds of places at a time (1,000,000 grains: ~0.3 s of a ~0.9 s rebuild).
template <class V>
void permute_gathered(V& v, const std::vector<std::uint32_t>& new_to_old, std::byte* scratch, int team) {
  using T = typename V::value_type;
  T* const tmp = reinterpret_cast<T*>(scratch);
  const long n = static_cast<long>(v.size());
#pragma omp parallel num_threads(team) if (team > 1)
  {
#pragma omp for schedule(static)
    for (long k = 0; k < n; ++k) new (tmp + k) T(v[new_to_old[k]]);
#pragma omp for schedule(static)
    for (long k = 0; k < n; ++k) v[k] = tmp[k];
  }
}

// Room for n elements in a freed (or kept) huge-page array, the first n advised before their
// first touch (huge_pages.hpp); the headroom of a kept block is left as it is.
template <class V>
void reserve_huge(V& v, std::size_t n) {
  if (v.capacity() < n) {
    V().swap(v);
    v.reserve(n);
  }
  advise_huge_pages(v.data(), n * sizeof(typename V::value_type));
}

}  // namespace

void DemWorld::reorder_bodies(std::vector<std::uint32_t>& sphere_order) {
  // Bodies (and their spheres) are sorted by the cell of their centre, so that neighbours in
  // space are neighbours in memory; ids keep their identity for history and outputs.
  auto& st = state_;
  const std::size_t nb = st.body_count();
  sphere_order.clear();
  if (nb < 2) return;
  Vec3 lo = st.body_x[0], hi = st.body_x[0];
  for (const auto& x : st.body_x) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  const double h = 2.0 * scratch_.max_radius + model_.settings.skin;
  const auto nx = static_cast<std::uint64_t>((hi.x() - lo.x()) / h) + 1;
  const auto ny = static_cast<std::uint64_t>((hi.y() - lo.y()) / h) + 1;
  const auto nz = static_cast<std::uint64_t>((hi.z() - lo.z()) / h) + 1;
  // Ghosts (a subdomain's bodies from owned_bodies() on) sort after every owned body.
  const auto owned = static_cast<long>(owned_bodies());
  const std::uint64_t ghost_key = nx * ny * nz;
  std::vector<std::uint64_t>& key = scratch_.rebuild.key;
  key.resize(nb);
  const long nbl = static_cast<long>(nb);
  const int team = team_size();
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
  for (long b = 0; b < nbl; ++b) {
    const Vec3 c = (st.body_x[b] - lo) / h;
    key[b] = (static_cast<std::uint64_t>(c.z()) * ny + static_cast<std::uint64_t>(c.y())) * nx +
             static_cast<std::uint64_t>(c.x()) + (b < owned ? 0 : ghost_key);
  }
  const bool keep = keep_rebuild_buffers();
  std::vector<std::uint32_t>& order = scratch_.rebuild.order;
  order.resize(nb);
  const std::uint64_t max_key = *std::max_element(key.begin(), key.end());
  if (max_key < 4 * static_cast<std::uint64_t>(nb) + 1024) {
    // Few cells per body (a bed): a counting sort by cell, stable, so the same order as the
    // sorts below at a fraction of their cost (50,000 grains: ~0.5 against ~3 ms).
    std::vector<std::uint32_t>& start = scratch_.rebuild.bucket_head;
    start.assign(static_cast<std::size_t>(max_key) + 2, 0);
    for (long b = 0; b < nbl; ++b) ++start[key[b] + 1];
    for (std::size_t c = 0; c + 1 < start.size(); ++c) start[c + 1] += start[c];
    for (long b = 0; b < nbl; ++b) order[start[key[b]]++] = static_cast<std::uint32_t>(b);
    empty_array(start, keep);
  } else if (max_key < (std::uint64_t(1) << 32)) {
    // Key and index in one word: a plain sort of those is the stable sort by key (ties in
    // index order), without the comparator's indirect loads.
    for (long b = 0; b < nbl; ++b) key[b] = (key[b] << 32) | static_cast<std::uint64_t>(b);
    std::sort(key.begin(), key.end());
    for (long b = 0; b < nbl; ++b) order[b] = static_cast<std::uint32_t>(key[b] & 0xffffffffu);
  } else {
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return key[a] < key[b]; });
  }
  bool identity = true;
  for (std::size_t i = 0; i < nb && identity; ++i) identity = order[i] == i;
  if (identity) {
    empty_array(key, keep);
    empty_array(order, keep);
    return;
  }
  // Sphere order follows the new body order.
  sphere_order.reserve(st.sphere_count());
  for (std::uint32_t b : order) {
    for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) sphere_order.push_back(st.body_first_sphere[b] + k);
  }
  // Every body and sphere array, with the order it follows.
  auto for_each_array = [&](auto&& apply) {
    apply(st.body_x, order), apply(st.body_v, order), apply(st.body_w, order), apply(st.body_q, order);
    apply(st.body_force, order), apply(st.body_torque, order), apply(st.body_mass, order);
    apply(st.body_inertia, order), apply(st.body_sphere_count, order), apply(st.body_shape, order);
    apply(st.body_scale, order), apply(st.body_id, order);
    apply(st.sphere_x, sphere_order), apply(st.sphere_offset, sphere_order), apply(st.sphere_radius, sphere_order);
    apply(st.sphere_material, sphere_order), apply(st.sphere_id, sphere_order);
  };
  // Arrays beyond the caches are gathered through one scratch block in huge pages
  // (permute_gathered); those of a bed that fits in the caches are permuted in place by cycle
  // walks, one array per job, the jobs shared among the threads (each with its own flags): a
  // walk waits on memory, so two threads permute about twice as fast. The moves are the same
  // either way, whichever thread makes them.
  const std::size_t scratch_bytes = std::max(nb * sizeof(Quat), st.sphere_count() * sizeof(Vec3));
  if (scratch_bytes >= kHugePageBytes) {
    auto& scratch = scratch_.rebuild.permute;
    reserve_huge(scratch, scratch_bytes);
    scratch.resize(scratch_bytes);
    for_each_array([&](auto& v, const std::vector<std::uint32_t>& to_old) {
      permute_gathered(v, to_old, scratch.data(), team);
    });
    empty_array(scratch, keep);
  } else {
    std::vector<std::function<void(std::vector<bool>&)>> jobs;
    for_each_array([&](auto& v, const std::vector<std::uint32_t>& to_old) {
      jobs.emplace_back([&v, &to_old](std::vector<bool>& done) { permute(v, to_old, done); });
    });
    const long n_jobs = static_cast<long>(jobs.size());
#pragma omp parallel num_threads(team) if (team > 1)
    {
      std::vector<bool> done;
#pragma omp for schedule(dynamic, 1)
      for (long k = 0; k < n_jobs; ++k) jobs[k](done);
    }
  }
  std::uint32_t s = 0;
  for (std::size_t b = 0; b < nb; ++b) {
    st.body_first_sphere[b] = s;
    for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) st.sphere_body[s + k] = static_cast<std::uint32_t>(b);
    s += st.body_sphere_count[b];
  }
  empty_array(key, keep);  // not held through the rest of the rebuild
  empty_array(order, keep);
}

void DemWorld::rebuild_neighbours() {
  const auto started = std::chrono::steady_clock::now();
  const int team = team_size();
  auto& st = state_;
  auto& nl = st.neighbours;
  const double skin = model_.settings.skin;

  // 0. What the rebuild makes again or the next force pass overwrites is released first, so
  //    that its pages are not resident while the saved histories and cell lists are (the
  //    rebuild is the run's memory peak): loads (zeroed by every force pass; a rebuild comes
  //    between the drift, their last reader, and the next force pass), build positions and
  //    the derived per-body scratch.
  const std::size_t nb_before = st.body_count();
  // Kept (grains frozen, or a small bed) the working arrays and these capacities stay
  // (RebuildScratch).
  const bool keep = keep_rebuild_buffers();
  RebuildScratch& scratch = scratch_.rebuild;
  // Spheres of grains at rest since the last build (old order): the pairs among those that
  // stay frozen are taken from the old list below instead of searched again.
  std::vector<std::uint8_t>& was_still = scratch.was_still;
  was_still.clear();
  if (nl.valid && scratch_.frozen > 0 && scratch_.frozen_since_build.size() == nb_before &&
      std::find(scratch_.frozen_since_build.begin(), scratch_.frozen_since_build.end(), 1) != scratch_.frozen_since_build.end()) {
    was_still.assign(st.sphere_count(), 0);
    for (std::size_t b = 0; b < nb_before; ++b) {
      if (!scratch_.frozen_since_build[b]) continue;
      for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) was_still[st.body_first_sphere[b] + k] = 1;
    }
  }
  empty_array(st.body_force, keep);
  empty_array(st.body_torque, keep);
  empty_array(nl.position_at_build, keep);
  empty_array(scratch_.body_inv_inertia, keep);
  empty_array(scratch_.body_pairs, keep);  // derived from the new list (prepare_scratch)
  empty_array(scratch_.body_pair_start, keep);

  {  // the saved histories and the cell lists end with this block, before the arrays above come back
    // 1. Keep the history of live contacts: grain pairs by sphere index (mapped to the new order
    //    after the reorder, below), walls by persistent sphere id.
    struct SavedPair {
      std::uint32_t i, j;  // i < j once mapped to the new order; hist oriented from i to j
      Vec3 hist;
    };
    struct Saved {
      std::uint64_t key;
      Vec3 hist;
    };
    std::vector<SavedPair, HugePageAllocator<SavedPair>> saved;
    std::vector<Saved> saved_walls;
    if (nl.valid) {
      // Sphere ranges, one per thread: each counts its live pairs, then writes them at its
      // offset (the order of one serial walk).
      const long nsl = static_cast<long>(nl.pair_start.size()) - 1;
      std::vector<std::size_t> live(static_cast<std::size_t>(std::max(team, 1)) + 1, 0);
      std::vector<std::vector<Saved>> walls(live.size() - 1);
      const long ranges = for_thread_ranges(team, nsl, [&](long t, long first, long last) {
        std::size_t n = 0;
        for (std::uint32_t p = nl.pair_start[first]; p < nl.pair_start[last]; ++p) {
          n += nl.pair_history[p].tangential.isZero(0.0) ? 0 : 1;
        }
        live[t + 1] = n;
        for (long i = first; i < last; ++i) {
          for (std::uint32_t p = nl.wall_start[i]; p < nl.wall_start[i + 1]; ++p) {
            const Vec3& h = nl.wall_history[p].tangential;
            if (h.isZero(0.0)) continue;
            walls[t].push_back({(std::uint64_t(st.sphere_id[i]) << 16) | nl.wall_index[p], h});
          }
        }
      });
      for (long r = 0; r < ranges; ++r) live[r + 1] += live[r];
      saved.reserve(live[ranges]);
      advise_huge_pages(saved.data(), saved.capacity() * sizeof(SavedPair));
      saved.resize(live[ranges]);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static, 1)
      for (long r = 0; r < ranges; ++r) {
        std::size_t k = live[r];
        for (long i = nsl * r / ranges; i < nsl * (r + 1) / ranges; ++i) {
          for (std::uint32_t p = nl.pair_start[i]; p < nl.pair_start[i + 1]; ++p) {
            const Vec3& h = nl.pair_history[p].tangential;
            if (h.isZero(0.0)) continue;
            saved[k++] = {static_cast<std::uint32_t>(i), nl.pair_j[p], h};
          }
        }
      }
      for (long r = 0; r < ranges; ++r) saved_walls.insert(saved_walls.end(), walls[r].begin(), walls[r].end());
      std::sort(saved_walls.begin(), saved_walls.end(), [](const Saved& a, const Saved& b) { return a.key < b.key; });
    }
    const std::vector<SavedMesh> saved_mesh = save_mesh_history();
    // The pair histories (saved, and rewritten in full below) are freed first, to keep the
    // rebuild's peak down: the reorder's scratch and, with several threads, the search's second
    // copy of part of the pair indices take their room. They come back in huge pages, ~35x
    // cheaper to fault in than small ones (in small pages, one thread had kept them: faulting
    // them in again had cost more than it saved).
    if (!keep) decltype(nl.pair_history)().swap(nl.pair_history);

    // 2. Spatial order; the saved pairs follow it, sorted so that each sphere's come together
    //    in the order of its new (sorted) neighbour list and are found by one merge walk.
    std::vector<std::uint32_t>& new_to_old = scratch.new_to_old;
    {
      reorder_bodies(new_to_old);
      if (!new_to_old.empty() && !saved.empty()) {
        std::vector<std::uint32_t>& old_to_new = scratch.old_to_new;
        old_to_new.resize(new_to_old.size());
        for (std::size_t n = 0; n < new_to_old.size(); ++n) old_to_new[new_to_old[n]] = static_cast<std::uint32_t>(n);
        for (SavedPair& sp : saved) {
          sp.i = old_to_new[sp.i];
          sp.j = old_to_new[sp.j];
          if (sp.i > sp.j) {
            std::swap(sp.i, sp.j);
            sp.hist = -sp.hist;
          }
        }
        // Bucketed in place by i (a counting sort that swaps each pair into its bucket), then
        // each bucket, a few pairs, by j: linear where a comparison sort of all of them took
        // most of the history save.
        const std::size_t nsp = new_to_old.size();
        std::vector<std::uint32_t>& head = scratch.bucket_head;
        head.assign(nsp + 1, 0);
        for (const SavedPair& sp : saved) ++head[sp.i + 1];
        for (std::size_t n = 0; n < nsp; ++n) head[n + 1] += head[n];
        std::vector<std::uint32_t>& next = scratch.bucket_next;
        next.assign(head.begin(), head.end() - 1);
        for (std::size_t n = 0; n < nsp; ++n) {
          while (next[n] < head[n + 1]) {
            SavedPair& sp = saved[next[n]];
            if (sp.i == n) {
              ++next[n];
            } else {
              std::swap(sp, saved[next[sp.i]++]);
            }
          }
        }
        empty_array(next, keep);
        for (std::size_t n = 0; n < nsp; ++n) {
          for (std::uint32_t a = head[n] + 1; a < head[n + 1]; ++a) {
            const SavedPair key = saved[a];
            std::uint32_t b = a;
            for (; b > head[n] && saved[b - 1].j > key.j; --b) saved[b] = saved[b - 1];
            saved[b] = key;
          }
        }
        empty_array(head, keep);
        empty_array(old_to_new, keep);
      }
    }
    update_spheres();
    const std::size_t ns = st.sphere_count();
    mark_moving_grains();

    // 2b. Grains at rest since the last build that stay frozen now ("still"): they and their
    //     spheres are where the old list was built from, so a pair of two of them is in the new
    //     list exactly when it was in the old one. Those pairs are carried (new indices, sorted
    //     by i then j), for the spheres whose whole stencil holds still spheres only (step 4).
    std::vector<std::uint8_t>& still = scratch.still;
    still.clear();
    scratch.carried.resize(static_cast<std::size_t>(std::max(team, 1)));
    for (auto& part : scratch.carried) part.clear();
    std::vector<std::pair<std::uint32_t, std::uint32_t>>& carried = scratch.carried[0];
    if (!was_still.empty()) {
      std::vector<BodyKinematics> kin(model_.mesh_bodies.size());
      for (std::size_t b = 0; b < kin.size(); ++b) kin[b] = mesh_body_kinematics(b, st.time);
      std::vector<std::uint8_t> active_now;
      classify_bodies(st.sphere_x, kin, active_now);
      still.assign(ns, 0);
      std::vector<std::uint32_t>& old_to_new = scratch.old_to_new;
      old_to_new.resize(ns);
      for (std::size_t n = 0; n < ns; ++n) {
        const std::uint32_t old = new_to_old.empty() ? static_cast<std::uint32_t>(n) : new_to_old[n];
        old_to_new[old] = static_cast<std::uint32_t>(n);
        still[n] = was_still[old] && !active_now[st.sphere_body[n]] ? 1 : 0;
      }
      // Old rows in thread ranges, joined in order (the serial walk's order).
      auto& parts = scratch.carried;
      const long old_rows = static_cast<long>(nl.pair_start.size()) - 1;
      const long carried_ranges = for_thread_ranges(team, old_rows, [&](long t, long first, long last) {
        // Moved out and back, as the search's lists below (their headers share a cache line).
        std::vector<std::pair<std::uint32_t, std::uint32_t>> out = std::move(parts[static_cast<std::size_t>(t)]);
        out.reserve(nl.pair_start[last] - nl.pair_start[first]);
        for (long i = first; i < last; ++i) {
          const std::uint32_t in = old_to_new[i];
          if (!still[in]) continue;
          for (std::uint32_t p = nl.pair_start[i]; p < nl.pair_start[i + 1]; ++p) {
            const std::uint32_t jn = old_to_new[nl.pair_j[p]];
            if (still[jn]) out.emplace_back(in, jn);
          }
        }
        parts[static_cast<std::size_t>(t)] = std::move(out);
      });
      for (long t = 1; t < carried_ranges; ++t) {
        carried.insert(carried.end(), parts[t].begin(), parts[t].end());
        parts[t].clear();
      }
      // The stable sort by cell keeps the order of grains that did not move unless the grid
      // itself moved (a grain left the bed's bounding box): then the pairs are ordered again.
      bool ordered = true;
      for (std::size_t k = 0; k < carried.size() && ordered; ++k) {
        ordered = carried[k].first < carried[k].second && (k == 0 || carried[k - 1] < carried[k]);
      }
      if (!ordered) {
        for (auto& c : carried) {
          if (c.first > c.second) std::swap(c.first, c.second);
        }
        std::sort(carried.begin(), carried.end());
      }
    }

    // 3. Bin spheres into cells of size 2 r_max + skin (counting sort).
    Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
    for (const auto& x : st.sphere_x) {
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
    }
    if (ns == 0) lo = hi = Vec3::Zero();
    double h = 2.0 * scratch_.max_radius + skin;
    // A few stray grains far away must not blow up the grid: grow cells to cap their number.
    auto dims = [&](double hh) {
      return Eigen::Vector3<long>(static_cast<long>((hi.x() - lo.x()) / hh) + 1,
                                  static_cast<long>((hi.y() - lo.y()) / hh) + 1,
                                  static_cast<long>((hi.z() - lo.z()) / hh) + 1);
    };
    Eigen::Vector3<long> nc = dims(h);
    const double cap = 4.0 * static_cast<double>(ns) + 1000.0;
    while (static_cast<double>(nc.x()) * nc.y() * nc.z() > cap) {
      h *= 1.26;
      nc = dims(h);
    }
    const long ncell = nc.x() * nc.y() * nc.z();
    std::vector<std::uint32_t>& cell_of = scratch.cell_of;
    cell_of.resize(ns);
    // Cell lists live only for the rebuild (they would add ~20 B per grain to the run's memory),
    // unless kept (RebuildScratch).
    std::vector<std::uint32_t>& cell_start = scratch.cell_start;
    cell_start.assign(static_cast<std::size_t>(ncell) + 1, 0);
    {
      const long nsl_cells = static_cast<long>(ns);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
      for (long s = 0; s < nsl_cells; ++s) {
        const Vec3 c = (st.sphere_x[s] - lo) / h;
        const long cx = std::min<long>(static_cast<long>(c.x()), nc.x() - 1);
        const long cy = std::min<long>(static_cast<long>(c.y()), nc.y() - 1);
        const long cz = std::min<long>(static_cast<long>(c.z()), nc.z() - 1);
        cell_of[s] = static_cast<std::uint32_t>((cz * nc.y() + cy) * nc.x() + cx);
      }
    }
    for (std::size_t s = 0; s < ns; ++s) ++cell_start[cell_of[s] + 1];
    for (long c = 0; c < ncell; ++c) cell_start[c + 1] += cell_start[c];
    std::vector<std::uint32_t>& cell_spheres = scratch.cell_spheres;
    cell_spheres.resize(ns);
    {
      std::vector<std::uint32_t>& fill = scratch.cell_fill;
      fill.assign(cell_start.begin(), cell_start.end() - 1);
      for (std::size_t s = 0; s < ns; ++s) cell_spheres[fill[cell_of[s]]++] = static_cast<std::uint32_t>(s);
      empty_array(fill, keep);
    }

    // 4. Pairs (i < j, different bodies, gap < skin). When the cells hold ascending index
    //    ranges (spheres are stored in cell order, as reorder_bodies leaves one-sphere grains),
    //    every sphere of a lower cell has a lower index, so only the cell itself and the 13
    //    cells after it can hold partners j > i: half the stencil (for_candidate_runs).
    //    Otherwise all 27 cells, cell by cell (for_candidates).
    const bool cells_ordered = std::is_sorted(cell_spheres.begin(), cell_spheres.end());
    // Cells in order hold consecutive spheres (cell_spheres[k] = k), so the half stencil is five
    // runs of consecutive sphere indices: i's own row from i + 1 to the cell after it, the next
    // row of its layer, and three rows of the next layer, each three cells wide. Walked in that
    // order the candidates come out ascending, as the sort below would leave them.
    const Vec3* const sphere_x = st.sphere_x.data();
    const double* const sphere_radius = st.sphere_radius.data();
    const std::uint32_t* const sphere_body = st.sphere_body.data();
    auto for_candidate_runs = [&](std::uint32_t i, auto&& visit) {
      const std::uint32_t ci = cell_of[i];
      const long cx = ci % nc.x(), cy = (ci / nc.x()) % nc.y(), cz = ci / (nc.x() * nc.y());
      const Vec3 xi = sphere_x[i];
      const double ri = sphere_radius[i];
      const std::uint32_t bi = sphere_body[i];
      auto run = [&](std::uint32_t first, std::uint32_t last) {
        for (std::uint32_t j = first; j < last; ++j) {
          if (sphere_body[j] == bi) continue;
          const double cut = ri + sphere_radius[j] + skin;
          if ((sphere_x[j] - xi).squaredNorm() < cut * cut) visit(j);
        }
      };
      const long x_lo = std::max(cx - 1, 0L), x_hi = std::min(cx + 1, nc.x() - 1);
      auto row = [&](long y, long z, long from_x) {
        if (y < 0 || y >= nc.y() || z >= nc.z()) return;
        const long base = (z * nc.y() + y) * nc.x();
        run(cell_start[base + from_x], cell_start[base + x_hi + 1]);
      };
      run(i + 1, cell_start[(cz * nc.y() + cy) * nc.x() + x_hi + 1]);
      row(cy + 1, cz, x_lo);
      for (long dy = -1; dy <= 1; ++dy) row(cy + dy, cz + 1, x_lo);
    };
    auto for_candidates = [&](std::uint32_t i, auto&& visit) {
      const std::uint32_t ci = cell_of[i];
      const long cx = ci % nc.x(), cy = (ci / nc.x()) % nc.y(), cz = ci / (nc.x() * nc.y());
      const Vec3 xi = st.sphere_x[i];
      const double ri = st.sphere_radius[i];
      const std::uint32_t bi = st.sphere_body[i];
      for (long dz = -1; dz <= 1; ++dz) {
        const long z = cz + dz;
        if (z < 0 || z >= nc.z()) continue;
        for (long dy = -1; dy <= 1; ++dy) {
          const long y = cy + dy;
          if (y < 0 || y >= nc.y()) continue;
          for (long dx = -1; dx <= 1; ++dx) {
            const long x = cx + dx;
            if (x < 0 || x >= nc.x()) continue;
            const long c = (z * nc.y() + y) * nc.x() + x;
            for (std::uint32_t k = cell_start[c]; k < cell_start[c + 1]; ++k) {
              const std::uint32_t j = cell_spheres[k];
              if (j <= i || st.sphere_body[j] == bi) continue;
              const double cut = ri + st.sphere_radius[j] + skin;
              if ((st.sphere_x[j] - xi).squaredNorm() < cut * cut) visit(j);
            }
          }
        }
      }
    };
    // One search per sphere: each thread appends the sorted candidates of its contiguous range
    // to its own list (thread 0's is the old pair list's storage), the counts give the offsets,
    // and the other threads' lists are copied in after thread 0's. (Counting first and filling
    // second searched everything twice.)
    // A still sphere whose 27 cells hold still spheres only takes its carried row: every
    // partner it could have is still, so the search would find that row again. The cells with
    // a moving sphere are marked, then their 27-cell neighbourhoods (near_moving): one look-up
    // per sphere instead of 27.
    std::vector<std::uint8_t>& cell_moving = scratch.cell_moving;
    std::vector<std::uint8_t>& near_moving = scratch.near_moving;
    cell_moving.clear();
    near_moving.clear();
    if (!still.empty()) {
      cell_moving.assign(static_cast<std::size_t>(ncell), 0);
      near_moving.assign(static_cast<std::size_t>(ncell), 0);
      for (std::size_t s = 0; s < ns; ++s) {
        if (!still[s]) cell_moving[cell_of[s]] = 1;
      }
      for (long c = 0; c < ncell; ++c) {
        if (!cell_moving[static_cast<std::size_t>(c)]) continue;
        const long cx = c % nc.x(), cy = (c / nc.x()) % nc.y(), cz = c / (nc.x() * nc.y());
        for (long z = std::max(0L, cz - 1); z <= std::min(nc.z() - 1, cz + 1); ++z) {
          for (long y = std::max(0L, cy - 1); y <= std::min(nc.y() - 1, cy + 1); ++y) {
            for (long x = std::max(0L, cx - 1); x <= std::min(nc.x() - 1, cx + 1); ++x) {
              near_moving[static_cast<std::size_t>((z * nc.y() + y) * nc.x() + x)] = 1;
            }
          }
        }
      }
    }
    auto stencil_still = [&](std::uint32_t i) { return still[i] && !near_moving[cell_of[i]]; };
    // Per sphere: takes its carried row; and the running cost of the rows (a searched row costs
    // ~10 carried ones), so that the threads' ranges are of equal work, not of equal length.
    std::vector<std::uint8_t>& carry_row = scratch.carry_row;
    std::vector<double>& row_work = scratch.row_work;
    carry_row.clear();
    row_work.clear();
    if (!still.empty()) {
      carry_row.assign(ns, 0);
      row_work.assign(ns + 1, 0.0);
      const long nsl_still = static_cast<long>(ns);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
      for (long i = 0; i < nsl_still; ++i) carry_row[i] = stencil_still(static_cast<std::uint32_t>(i)) ? 1 : 0;
      for (std::size_t i = 0; i < ns; ++i) row_work[i + 1] = row_work[i] + (carry_row[i] ? 1.0 : 10.0);
    }
    const std::size_t old_pairs = nl.pair_j.size();
    nl.pair_start.assign(ns + 1, 0);
    // Rows (pairs, walls, mesh entries) for the owned spheres only: a subdomain's ghosts sort
    // after them, so every pair with an owned sphere is in an owned sphere's row, and a pair of
    // two ghosts would load grains whose owners compute their own loads.
    const auto listed_rows = static_cast<std::uint32_t>(owned_spheres());
    const long nsl = static_cast<long>(ns);
    std::vector<std::vector<std::uint32_t>>& lists = scratch.lists;
    lists.resize(static_cast<std::size_t>(std::max(team, 1)));
    for (auto& list : lists) list.clear();
    std::vector<std::int64_t> carried_here(lists.size(), 0);
    lists[0].swap(nl.pair_j);
    lists[0].clear();
    const long ranges = for_thread_ranges(team, nsl, [&](long t, long first, long last) {
      // The thread's list is moved out and back: a vector in the shared array has its header
      // (the end pointer every push writes) on one cache line with the other threads'.
      std::vector<std::uint32_t> out = std::move(lists[static_cast<std::size_t>(t)]);
      if (t > 0) {
        // Sized from the old list's pairs per sphere, a sixteenth over: grown an eighth at a
        // time from nothing, it was copied (and faulted in) ~50 times per rebuild.
        const std::size_t expected = old_pairs * static_cast<std::size_t>(last - first) / std::max<std::size_t>(ns, 1);
        out.reserve(expected + expected / 16 + 1024);
      }
      std::int64_t carried_rows = 0;
      auto push = [&](std::uint32_t j) {
        // Grown by an eighth, not doubled: thread 0's list becomes the pair list.
        if (out.size() == out.capacity()) out.reserve(out.size() + out.size() / 8 + 1024);
        out.push_back(j);
      };
      auto row = std::lower_bound(carried.begin(), carried.end(), std::pair<std::uint32_t, std::uint32_t>(first, 0));
      for (long i = first; i < last; ++i) {
        const std::size_t begin = out.size();
        const auto ii = static_cast<std::uint32_t>(i);
        if (ii >= listed_rows) {
          // A ghost's row: its partners j > i are ghosts too, whose loads no one here keeps.
        } else if (!carry_row.empty() && carry_row[ii]) {
          while (row != carried.end() && row->first < ii) ++row;
          for (; row != carried.end() && row->first == ii; ++row) push(row->second);
          ++carried_rows;
        } else {
          if (cells_ordered) {
            for_candidate_runs(ii, push);
          } else {
            for_candidates(ii, push);
            // Sorted j gives a memory-friendly access order and makes the list canonical.
            std::sort(out.begin() + static_cast<long>(begin), out.end());
          }
        }
        nl.pair_start[i + 1] = static_cast<std::uint32_t>(out.size() - begin);
      }
      lists[static_cast<std::size_t>(t)] = std::move(out);
      carried_here[static_cast<std::size_t>(t)] = carried_rows;
    }, row_work.empty() ? nullptr : &row_work);
    for (const std::int64_t c : carried_here) carried_rows_ += c;
    for (std::size_t i = 0; i < ns; ++i) nl.pair_start[i + 1] += nl.pair_start[i];
    const std::size_t npairs = nl.pair_start[ns];
    // Regrown with 10 % headroom, so that the pair count's small ups and downs between rebuilds
    // do not re-map (and fault in) the list each time; untouched headroom pages are not
    // resident. The history (freed above with several threads) is allocated again only now,
    // when the other threads' lists are gone.
    nl.pair_j.swap(lists[0]);
    if (npairs > nl.pair_j.capacity()) nl.pair_j.reserve(npairs + npairs / 10);
    for (long t = 1; t < ranges; ++t) {
      std::vector<std::uint32_t>& part = lists[static_cast<std::size_t>(t)];
      nl.pair_j.insert(nl.pair_j.end(), part.begin(), part.end());
      empty_array(part, keep);
    }
    // The cells have served: released before the history comes back, the rebuild's peak (at
    // 200,000 grains, ~13 B per grain less).
    empty_array(cell_of, keep);
    empty_array(cell_start, keep);
    empty_array(cell_spheres, keep);
    empty_array(cell_moving, keep);
    empty_array(near_moving, keep);
    if (npairs > nl.pair_history.capacity()) {
      // Fresh storage (always, unless the arrays are kept): faulted in as huge pages where it can
      // be, up to the pairs' end only (the headroom stays unmapped until used).
      decltype(nl.pair_history)().swap(nl.pair_history);
      nl.pair_history.reserve(npairs + npairs / 10);
      advise_huge_pages(nl.pair_history.data(), npairs * sizeof(ContactHistory));
    }
    nl.pair_history.assign(npairs, ContactHistory{});
    // The live contacts' histories, by one merge walk per range over the sorted saved pairs.
  #pragma omp parallel for num_threads(team) if (team > 1) schedule(static, 1)
    for (long r = 0; r < ranges; ++r) {
      const long first = nsl * r / ranges, last = nsl * (r + 1) / ranges;
      auto it = std::lower_bound(saved.begin(), saved.end(), static_cast<std::uint32_t>(first),
                                 [](const SavedPair& sp, std::uint32_t key) { return sp.i < key; });
      for (long i = first; i < last; ++i) {
        while (it != saved.end() && it->i < i) ++it;  // live contacts of earlier spheres now out of reach
        for (std::uint32_t q = nl.pair_start[i]; q < nl.pair_start[i + 1] && it != saved.end() && it->i == i; ++q) {
          const std::uint32_t j = nl.pair_j[q];
          while (it != saved.end() && it->i == i && it->j < j) ++it;
          if (it != saved.end() && it->i == i && it->j == j) nl.pair_history[q].tangential = (it++)->hist;
        }
      }
    }

    // 5. Wall candidates.
    //    Per thread range, joined in range order (thread 0 writes the lists themselves).
    nl.wall_start.assign(ns + 1, 0);
    nl.wall_index.clear();
    nl.wall_history.clear();
    {
      struct WallPart {
        std::vector<std::uint16_t> index;
        std::vector<ContactHistory> history;
      };
      std::vector<WallPart> parts(static_cast<std::size_t>(std::max(team, 1)));
      const long wall_ranges = for_thread_ranges(team, nsl, [&](long t, long first, long last) {
        std::vector<std::uint16_t>& index = t == 0 ? nl.wall_index : parts[t].index;
        std::vector<ContactHistory>& history = t == 0 ? nl.wall_history : parts[t].history;
        for (long s = first; s < last; ++s) {
          const std::size_t before = index.size();
          for (std::size_t w = 0; w < model_.walls.size() && static_cast<std::uint32_t>(s) < listed_rows; ++w) {
            Vec3 n;
            const double d = model_.walls[w].distance(st.sphere_x[s], n);
            if (d < st.sphere_radius[s] + skin) {
              index.push_back(static_cast<std::uint16_t>(w));
              ContactHistory hist;
              const std::uint64_t key = (std::uint64_t(st.sphere_id[s]) << 16) | w;
              auto it = std::lower_bound(saved_walls.begin(), saved_walls.end(), key,
                                         [](const Saved& a, std::uint64_t k) { return a.key < k; });
              if (it != saved_walls.end() && it->key == key) hist.tangential = it->hist;
              history.push_back(hist);
            }
          }
          nl.wall_start[s + 1] = static_cast<std::uint32_t>(index.size() - before);  // counts, summed below
        }
      });
      for (long t = 1; t < wall_ranges; ++t) {
        nl.wall_index.insert(nl.wall_index.end(), parts[t].index.begin(), parts[t].index.end());
        nl.wall_history.insert(nl.wall_history.end(), parts[t].history.begin(), parts[t].history.end());
      }
      for (std::size_t s = 0; s < ns; ++s) nl.wall_start[s + 1] += nl.wall_start[s];
    }

    // 6. Mesh-body candidates from the positions now.
    build_mesh_entries(saved_mesh, st.sphere_x);
    if (!keep) scratch_.rebuild = RebuildScratch{};  // as the block's own arrays were
  }

  reserve_huge(nl.position_at_build, st.sphere_x.size());
  nl.position_at_build.assign(st.sphere_x.begin(), st.sphere_x.end());
  reserve_huge(st.body_force, nb_before);
  st.body_force.assign(nb_before, Vec3::Zero());
  reserve_huge(st.body_torque, nb_before);
  st.body_torque.assign(nb_before, Vec3::Zero());
  ++nl.builds;
  nl.valid = true;
  freeze_inactive();  // before the scratch: the force chunks weigh frozen grains by it
  scratch_.frozen_since_build.resize(scratch_.body_active.size());
  for (std::size_t b = 0; b < scratch_.body_active.size(); ++b) scratch_.frozen_since_build[b] = scratch_.body_active[b] ? 0 : 1;
  if (!keep_rebuild_buffers()) scratch_.rebuild = RebuildScratch{};
  prepare_scratch();
  rebuild_seconds_ += seconds_since(started);
}

void DemWorld::prepare_scratch(bool bodies_changed) {
  // Derived from the neighbour list and the body order of the last rebuild. The per-sphere and
  // per-body maps run on the team: on a long bed at rest they are a walk over every grain at
  // every rebuild.
  const auto& st = state_;
  const auto& nl = st.neighbours;
  const int team = team_size();
  const std::size_t ns = st.sphere_count();
  const std::size_t nm = nl.mesh_body.size();
  const std::size_t nb = st.body_count();
  if (bodies_changed || scratch_.body_inv_inertia.size() != nb) {
    scratch_.body_inv_inertia.resize(nb);
    const long nbl = static_cast<long>(nb);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
    for (long b = 0; b < nbl; ++b) scratch_.body_inv_inertia[b] = 1.0 / st.body_inertia[b].minCoeff();
    scratch_.grain_material = st.sphere_material.empty() ? -1 : st.sphere_material[0];
    for (const std::int32_t m : st.sphere_material) {
      if (m != scratch_.grain_material) scratch_.grain_material = -1;
    }
  }
  scratch_.mesh_load_count.assign(nm, 0);
  scratch_.mesh_loads.resize(nm * kMeshSlots);
  scratch_.sphere_idle.assign(ns, 0);
  scratch_.active_bodies.clear();
  if (scratch_.frozen > 0) {
    scratch_.active_bodies.reserve(nb - scratch_.frozen);
    for (std::size_t b = 0; b < nb; ++b) {
      if (scratch_.body_active[b]) scratch_.active_bodies.push_back(static_cast<std::uint32_t>(b));
    }
    const long nsl = static_cast<long>(ns);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
    for (long i = 0; i < nsl; ++i) {
      if (scratch_.sphere_active[i] || nl.mesh_start[i + 1] != nl.mesh_start[i]) continue;
      bool idle = true;
      for (std::uint32_t p = nl.pair_start[i]; p < nl.pair_start[i + 1] && idle; ++p) idle = !scratch_.sphere_active[nl.pair_j[p]];
      scratch_.sphere_idle[i] = idle ? 1 : 0;
    }
  }
  scratch_.loaded_bodies.clear();
  scratch_.busy_spheres.clear();
  if (scratch_.frozen > 0) {
    std::vector<std::uint8_t> loaded(scratch_.body_active.begin(), scratch_.body_active.end());
    for (std::size_t i = 0; i < ns; ++i) {
      if (scratch_.sphere_idle[i]) continue;
      scratch_.busy_spheres.push_back(static_cast<std::uint32_t>(i));
      loaded[st.sphere_body[i]] = 1;
      for (std::uint32_t p = nl.pair_start[i]; p < nl.pair_start[i + 1]; ++p) loaded[st.sphere_body[nl.pair_j[p]]] = 1;
    }
    for (std::size_t b = 0; b < nb; ++b) {
      if (loaded[b]) scratch_.loaded_bodies.push_back(static_cast<std::uint32_t>(b));
    }
  }
  if (model_.settings.kernel == ForceKernel::fast) {
    if (bodies_changed) build_body_pairs();
    partition_chunks();
    scratch_.chunk_loaded.resize(scratch_.chunk_body.size());
    scratch_.chunk_busy.resize(scratch_.chunk_body.size());
    for (std::size_t c = 0; c < scratch_.chunk_body.size(); ++c) {
      scratch_.chunk_loaded[c] = static_cast<std::uint32_t>(
          std::lower_bound(scratch_.loaded_bodies.begin(), scratch_.loaded_bodies.end(), scratch_.chunk_body[c]) - scratch_.loaded_bodies.begin());
      const std::uint32_t first_sphere = scratch_.chunk_body[c] < nb ? st.body_first_sphere[scratch_.chunk_body[c]]
                                                              : static_cast<std::uint32_t>(ns);
      scratch_.chunk_busy[c] = static_cast<std::uint32_t>(
          std::lower_bound(scratch_.busy_spheres.begin(), scratch_.busy_spheres.end(), first_sphere) - scratch_.busy_spheres.begin());
    }
    return;
  }
  // Reference kernel: the reverse index (for each sphere, the pairs in which it is j,
  // ascending) and the per-contact result slots.
  const std::size_t npairs = nl.pair_j.size();
  scratch_.rev_start.assign(ns + 1, 0);
  for (std::uint32_t j : nl.pair_j) ++scratch_.rev_start[j + 1];
  for (std::size_t s = 0; s < ns; ++s) scratch_.rev_start[s + 1] += scratch_.rev_start[s];
  scratch_.rev_pair.resize(npairs);
  {
    std::vector<std::uint32_t> fill(scratch_.rev_start.begin(), scratch_.rev_start.end() - 1);
    for (std::size_t i = 0; i < ns; ++i) {
      for (std::uint32_t p = nl.pair_start[i]; p < nl.pair_start[i + 1]; ++p) scratch_.rev_pair[fill[nl.pair_j[p]]++] = p;
    }
  }
  scratch_.pair_force.resize(npairs);
  scratch_.pair_torque_i.resize(npairs);
  scratch_.pair_torque_j.resize(npairs);
  scratch_.wall_force.resize(nl.wall_index.size());
  scratch_.wall_torque.resize(nl.wall_index.size());
  scratch_.sphere_force.resize(ns);
  scratch_.sphere_torque.resize(ns);
  scratch_.mesh_force.resize(nm);
  scratch_.mesh_torque.resize(nm);
}

void DemWorld::build_body_pairs() {
  const auto& st = state_;
  const auto& nl = st.neighbours;
  const std::size_t nb = st.body_count();
  scratch_.body_pair_start.clear();
  scratch_.body_pairs.clear();
  scratch_.body_pairs_held = false;
  // Frozen grains keep the sphere rows (their pairs among frozen grains are skipped pair by pair).
  if (scratch_.all_spheres || nb == 0 || scratch_.frozen > 0) return;
  for (std::size_t b = 0; b < nb; ++b) {
    if (st.body_sphere_count[b] > 2) return;
  }
  const int team = team_size();
  const long nbl = static_cast<long>(nb);
  // Each body's (at most two) sphere rows are sorted by partner sphere, so by partner body:
  // one merge walk per body groups them, counting first and filling after at the offsets.
  auto walk = [&](std::uint32_t a, auto&& emit) {
    const std::uint32_t first = st.body_first_sphere[a];
    const std::uint32_t rows = st.body_sphere_count[a];
    std::uint32_t p[2] = {nl.pair_start[first], rows > 1 ? nl.pair_start[first + 1] : 0};
    const std::uint32_t end[2] = {nl.pair_start[first + 1], rows > 1 ? nl.pair_start[first + 2] : 0};
    while (p[0] < end[0] || p[1] < end[1]) {
      std::uint32_t b = std::numeric_limits<std::uint32_t>::max();
      for (int r = 0; r < 2; ++r) {
        if (p[r] < end[r]) b = std::min(b, st.sphere_body[nl.pair_j[p[r]]]);
      }
      BodyPair rec{first, st.body_first_sphere[b], {0, 0}, 0, 0};
      bool later = b > a;
      for (std::uint32_t r = 0; r < 2; ++r) {
        for (; p[r] < end[r] && st.sphere_body[nl.pair_j[p[r]]] == b; ++p[r]) {
          const std::uint32_t t = nl.pair_j[p[r]] - st.body_first_sphere[b];
          const std::uint32_t k = 2 * r + t;
          later = later && t < 2 && !(rec.present & (1u << k)) &&
                  (t == 0 || !(rec.present & (1u << (2 * r))) || p[r] == rec.row_pair[r] + 1);  // BodyPair::pair
          if (!later) break;
          if (!(rec.present & (3u << (2 * r)))) rec.row_pair[r] = p[r];  // the row's first candidate
          rec.present |= static_cast<std::uint8_t>(1u << k);
        }
      }
      if (!later) return false;
      emit(rec);
    }
    return true;
  };
  // Counted first, then written at each body's offset: freed at every rebuild, the records
  // come back in huge pages (a small page fault costs ~10 us on the bench VM, ~1,000 of them).
  std::vector<std::uint32_t> start(nb + 1, 0);
  int usable = 1;
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static) reduction(min : usable)
  for (long a = 0; a < nbl; ++a) {
    std::uint32_t n = 0;
    if (!walk(static_cast<std::uint32_t>(a), [&](const BodyPair&) { ++n; })) usable = 0;
    start[a + 1] = n;
  }
  // Every pair of the list must go from a body to a later one (the list's order follows the
  // bodies'); otherwise the force pass keeps to the sphere rows.
  if (!usable) return;
  for (std::size_t a = 0; a < nb; ++a) start[a + 1] += start[a];
  if (start[nb] > scratch_.body_pairs.capacity()) {
    decltype(scratch_.body_pairs)().swap(scratch_.body_pairs);
    scratch_.body_pairs.reserve(start[nb] + start[nb] / 10);
    advise_huge_pages(scratch_.body_pairs.data(), start[nb] * sizeof(BodyPair));
  }
  scratch_.body_pairs.resize(start[nb]);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
  for (long a = 0; a < nbl; ++a) {
    BodyPair* out = scratch_.body_pairs.data() + start[a];
    walk(static_cast<std::uint32_t>(a), [&](const BodyPair& rec) { *out++ = rec; });
  }
  scratch_.body_pair_start = std::move(start);
  refresh_body_pair_held();  // the touched bits from the histories the rebuild carried over
}

void DemWorld::refresh_body_pair_held() {
  const auto& history = state_.neighbours.pair_history;
  for (BodyPair& rec : scratch_.body_pairs) {
    rec.held = 0;
    for (std::uint32_t k = 0; k < 4; ++k) {
      if ((rec.present & (1u << k)) && !history[rec.pair(k)].tangential.isZero(0.0)) {
        rec.held |= static_cast<std::uint8_t>(1u << k);
      }
    }
  }
  scratch_.body_pairs_held = true;
}

void DemWorld::partition_chunks() {
  // Contiguous body ranges of about equal work (pairs, walls, mesh entries): one for one thread,
  // kForceChunksPerThread per thread of DemSettings::threads otherwise; fixed by the neighbour
  // list alone, so results depend on the thread count setting but not on how many threads
  // OpenMP actually provides.
  const auto& st = state_;
  const auto& nl = st.neighbours;
  const std::size_t nb = st.body_count();
  const auto threads = static_cast<std::size_t>(std::max(1, model_.settings.threads));
  const std::size_t chunks = threads > 1 ? threads * kForceChunksPerThread : 1;
  const int team = team_size();
  scratch_.chunk_body.assign(chunks + 1, static_cast<std::uint32_t>(nb));
  scratch_.chunk_body[0] = 0;
  if (chunks > 1) {
    // Cost in candidate pairs: a pair touching at the build positions counts 1 + 2 (it goes
    // through the law; with the screw in the 50k bed, 1 + 0 left the lower chunks 20-30 % slower
    // than the upper, 1 + 2 balanced them within 1 %; neutral on the bed alone and on bispheres).
    // The build positions, not the current ones: a restart must find the same chunks.
    // Per body on the team, summed in body order after (the same sums as one walk: every
    // term is a small multiple of 1/2, exact in double).
    const Vec3* const x_build = nl.position_at_build.data();
    std::vector<double>& cost = scratch_.rebuild.chunk_cost;  // kept as the rebuild's arrays are
    cost.assign(nb + 1, 0.0);
    const long nbl = static_cast<long>(nb);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(static)
    for (long b = 0; b < nbl; ++b) {
      double c = 0;
      for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) {
        const std::uint32_t s = st.body_first_sphere[b] + k;
        c += 1.0;
        if (scratch_.sphere_idle[s]) continue;  // skipped by the force pass
        c += (nl.pair_start[s + 1] - nl.pair_start[s]) + 0.5 * (nl.wall_start[s + 1] - nl.wall_start[s]) +
             8.0 * (nl.mesh_start[s + 1] - nl.mesh_start[s]);
        const Vec3 xs = x_build[s];
        const double rs = st.sphere_radius[s];
        for (std::uint32_t p = nl.pair_start[s]; p < nl.pair_start[s + 1]; ++p) {
          const std::uint32_t j = nl.pair_j[p];
          const double reach = rs + st.sphere_radius[j];
          c += (x_build[j] - xs).squaredNorm() < reach * reach ? 2.0 : 0.0;
        }
      }
      cost[b + 1] = c;
    }
    for (std::size_t b = 0; b < nb; ++b) cost[b + 1] += cost[b];
    for (std::size_t c = 1; c < chunks; ++c) {
      const double target = cost[nb] * static_cast<double>(c) / static_cast<double>(chunks);
      const auto it = std::lower_bound(cost.begin(), cost.end(), target);
      scratch_.chunk_body[c] = std::max(scratch_.chunk_body[c - 1], static_cast<std::uint32_t>(it - cost.begin()));
    }
    empty_array(cost, keep_rebuild_buffers());
  }
  scratch_.spill_force.resize(chunks);
  scratch_.spill_torque.resize(chunks);
  scratch_.chunk_scan.resize(chunks);
  scratch_.chunk_contacts.resize(chunks);
  while (scratch_.chunk_batch.size() < chunks) scratch_.chunk_batch.push_back(std::make_unique<ContactBatch>());
  while (scratch_.chunk_wall_batch.size() < chunks) scratch_.chunk_wall_batch.push_back(std::make_unique<ContactBatch>());
  scratch_.reserve_clump_blocks(chunks);
  const long nchunks = static_cast<long>(chunks);
#pragma omp parallel for num_threads(team) if (team > 1) schedule(dynamic, 1)
  for (long c = 0; c < nchunks; ++c) {
    const std::uint32_t end = scratch_.chunk_body[c + 1];
    std::uint32_t last = 0;  // one past the highest body this chunk's pairs reach beyond its end
    for (std::uint32_t b = scratch_.chunk_body[c]; b < end; ++b) {
      for (std::uint32_t k = 0; k < st.body_sphere_count[b]; ++k) {
        const std::uint32_t s = st.body_first_sphere[b] + k;
        for (std::uint32_t p = nl.pair_start[s]; p < nl.pair_start[s + 1]; ++p) {
          const std::uint32_t bj = st.sphere_body[nl.pair_j[p]];
          if (bj >= end) last = std::max(last, bj + 1 - end);
        }
      }
    }
    scratch_.spill_force[c].assign(last, Vec3::Zero());
    scratch_.spill_torque[c].assign(last, Vec3::Zero());
  }
}

}  // namespace helica
