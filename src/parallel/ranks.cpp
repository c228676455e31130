#include "parallel/ranks.hpp"

#include <algorithm>
#include <cstdlib>
#include <string>

#include "core/error.hpp"

#if defined(HELICA_WITH_MPI)
#include <mpi.h>
#endif

namespace helica {

namespace {

// Whether an MPI launcher started this process (Open MPI's mpirun, PMI/PMIx-based srun and
// MPICH's hydra set these); a plain start stays without MPI, as a build without it.
bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE", "MPI_LOCALNRANKS"}) {
    if (std::getenv(v) != nullptr) return true;
  }
  return false;
}

#if !defined(HELICA_WITH_MPI)
// The number of processes the launcher started, where it says (0: it does not).
long launched_processes() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"}) {
    if (const char* n = std::getenv(v)) return std::strtol(n, nullptr, 10);
  }
  return 0;
}
#endif

#if defined(HELICA_WITH_MPI)
MPI_Comm comm_of(int handle) { return MPI_Comm_f2c(static_cast<MPI_Fint>(handle)); }

void check(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw Error(std::string("MPI: ") + what + " failed");
}

// Where each rank's string lies in the gathered buffer (MPI counts are ints: 2 GB in all).
struct Layout {
  std::vector<int> counts, offsets;
  std::string all;
  std::vector<std::string> pieces() const {
    std::vector<std::string> out;
    for (std::size_t r = 0; r < counts.size(); ++r) out.push_back(all.substr(offsets[r], counts[r]));
    return out;
  }
};

Layout layout(const std::vector<long long>& sizes) {
  Layout at;
  long long total = 0;
  for (long long s : sizes) {
    if (total + s > 2147483647LL) throw Error("MPI: the ranks' results exceed 2 GB");
    at.offsets.push_back(static_cast<int>(total));
    at.counts.push_back(static_cast<int>(s));
    total += s;
  }
  at.all.resize(static_cast<std::size_t>(total));
  return at;
}
#endif

}  // namespace

bool Ranks::built_with_mpi() {
#if defined(HELICA_WITH_MPI)
  return true;
#else
  return false;
#endif
}

Ranks::Ranks(int* argc, char*** argv) {
#if defined(HELICA_WITH_MPI)
  if (!launched_by_mpi()) return;
  int provided = 0;
  check(MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
  started_mpi_ = true;
  with_mpi_ = true;
  comm_ = static_cast<int>(MPI_Comm_c2f(MPI_COMM_WORLD));
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
#else
  (void)argc;
  (void)argv;
  // Without MPI each of N launched copies would think itself alone and run the whole job into
  // the same files.
  if (launched_by_mpi() && launched_processes() > 1) {
    throw Error("this helica was built without MPI (no libopenmpi-dev when it was configured, or -DHELICA_MPI=OFF) "
                "and was started on " + std::to_string(launched_processes()) +
                " MPI processes: rebuild it with MPI, or start it without mpirun/srun");
  }
#endif
}

Ranks::~Ranks() {
#if defined(HELICA_WITH_MPI)
  if (owns_comm_) {
    MPI_Comm c = comm_of(comm_);
    MPI_Comm_free(&c);
  }
  if (started_mpi_) MPI_Finalize();
#endif
}

std::unique_ptr<Ranks> Ranks::split(int group) const {
  if (group < 0) throw Error("Ranks::split: a group is a number >= 0");
  auto out = std::make_unique<Ranks>();
#if defined(HELICA_WITH_MPI)
  if (with_mpi_) {
    MPI_Comm c = MPI_COMM_NULL;
    check(MPI_Comm_split(comm_of(comm_), group, rank_, &c), "MPI_Comm_split");
    out->with_mpi_ = true;
    out->owns_comm_ = true;
    out->comm_ = static_cast<int>(MPI_Comm_c2f(c));
    MPI_Comm_rank(c, &out->rank_);
    MPI_Comm_size(c, &out->size_);
  }
#endif
  return out;
}

void Ranks::barrier() const {
#if defined(HELICA_WITH_MPI)
  if (with_mpi_) check(MPI_Barrier(comm_of(comm_)), "MPI_Barrier");
#endif
}

bool Ranks::any(bool mine) const {
#if defined(HELICA_WITH_MPI)
  if (with_mpi_) {
    int in = mine ? 1 : 0, out = 0;
    check(MPI_Allreduce(&in, &out, 1, MPI_INT, MPI_LOR, comm_of(comm_)), "MPI_Allreduce");
    return out != 0;
  }
#endif
  return mine;
}

std::vector<std::string> Ranks::gather(const std::string& mine) const {
#if defined(HELICA_WITH_MPI)
  if (with_mpi_) {
    const long long n = static_cast<long long>(mine.size());
    std::vector<long long> sizes(root() ? static_cast<std::size_t>(size_) : 0);
    check(MPI_Gather(&n, 1, MPI_LONG_LONG, sizes.data(), 1, MPI_LONG_LONG, 0, comm_of(comm_)), "MPI_Gather");
    Layout at = layout(sizes);
    check(MPI_Gatherv(mine.data(), static_cast<int>(n), MPI_CHAR, at.all.data(), at.counts.data(), at.offsets.data(),
                      MPI_CHAR, 0, comm_of(comm_)),
          "MPI_Gatherv");
    return at.pieces();
  }
#endif
  return {mine};
}

std::vector<std::string> Ranks::all_gather(const std::string& mine) const {
#if defined(HELICA_WITH_MPI)
  if (with_mpi_) {
    const long long n = static_cast<long long>(mine.size());
    std::vector<long long> sizes(static_cast<std::size_t>(size_));
    check(MPI_Allgather(&n, 1, MPI_LONG_LONG, sizes.data(), 1, MPI_LONG_LONG, comm_of(comm_)), "MPI_Allgather");
    Layout at = layout(sizes);
    check(MPI_Allgatherv(mine.data(), static_cast<int>(n), MPI_CHAR, at.all.data(), at.counts.data(),
                         at.offsets.data(), MPI_CHAR, comm_of(comm_)),
          "MPI_Allgatherv");
    return at.pieces();
  }
#endif
  return {mine};
}

void Ranks::broadcast(std::string& bytes) const {
#if defined(HELICA_WITH_MPI)
  if (with_mpi_) {
    long long n = static_cast<long long>(bytes.size());
    check(MPI_Bcast(&n, 1, MPI_LONG_LONG, 0, comm_of(comm_)), "MPI_Bcast");
    bytes.resize(static_cast<std::size_t>(n));
    // In pieces below MPI's int counts.
    constexpr long long kPiece = 1LL << 30;
    for (long long at = 0; at < n; at += kPiece) {
      check(MPI_Bcast(bytes.data() + at, static_cast<int>(std::min(kPiece, n - at)), MPI_CHAR, 0, comm_of(comm_)),
            "MPI_Bcast");
    }
  }
#endif
  (void)bytes;
}

unsigned Ranks::any_bits(unsigned mine) const {
#if defined(HELICA_WITH_MPI)
  if (with_mpi_) {
    unsigned out = 0;
    check(MPI_Allreduce(&mine, &out, 1, MPI_UNSIGNED, MPI_BOR, comm_of(comm_)), "MPI_Allreduce");
    return out;
  }
#endif
  return mine;
}

void Ranks::sum(std::vector<std::int64_t>& values) const {
#if defined(HELICA_WITH_MPI)
  if (with_mpi_ && !values.empty()) {
    if (values.size() > 2147483647u) throw Error("MPI: too many values to sum");
    check(MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_INT64_T, MPI_SUM,
                        comm_of(comm_)),
          "MPI_Allreduce");
  }
#endif
  (void)values;
}

std::vector<std::string> Ranks::exchange(const std::vector<std::string>& out,
                                         const std::vector<std::size_t>* sizes) const {
  if (out.size() != static_cast<std::size_t>(size_)) throw Error("Ranks::exchange: one message per rank expected");
  std::vector<std::string> in(static_cast<std::size_t>(size_));
#if defined(HELICA_WITH_MPI)
  if (with_mpi_) {
    std::vector<long long> send_n(out.size()), recv_n(out.size());
    for (std::size_t r = 0; r < out.size(); ++r) send_n[r] = static_cast<long long>(out[r].size());
    if (sizes) {
      if (sizes->size() != out.size()) throw Error("Ranks::exchange: one size per rank expected");
      for (std::size_t r = 0; r < out.size(); ++r) recv_n[r] = static_cast<long long>((*sizes)[r]);
    } else {
      check(MPI_Alltoall(send_n.data(), 1, MPI_LONG_LONG, recv_n.data(), 1, MPI_LONG_LONG, comm_of(comm_)),
            "MPI_Alltoall");
    }
    std::vector<MPI_Request> requests;
    requests.reserve(2 * out.size());
    constexpr int kTag = 7201;
    for (std::size_t r = 0; r < out.size(); ++r) {
      if (static_cast<int>(r) == rank_) continue;
      if (recv_n[r] > 2147483647LL || send_n[r] > 2147483647LL) throw Error("MPI: a message between two ranks exceeds 2 GB");
      if (recv_n[r] > 0) {
        in[r].resize(static_cast<std::size_t>(recv_n[r]));
        requests.emplace_back();
        check(MPI_Irecv(in[r].data(), static_cast<int>(recv_n[r]), MPI_CHAR, static_cast<int>(r), kTag, comm_of(comm_),
                        &requests.back()),
              "MPI_Irecv");
      }
    }
    for (std::size_t r = 0; r < out.size(); ++r) {
      if (static_cast<int>(r) == rank_ || send_n[r] == 0) continue;
      requests.emplace_back();
      check(MPI_Isend(out[r].data(), static_cast<int>(send_n[r]), MPI_CHAR, static_cast<int>(r), kTag, comm_of(comm_),
                      &requests.back()),
            "MPI_Isend");
    }
    check(MPI_Waitall(static_cast<int>(requests.size()), requests.data(), MPI_STATUSES_IGNORE), "MPI_Waitall");
  }
#endif
  in[static_cast<std::size_t>(rank_)] = out[static_cast<std::size_t>(rank_)];
  return in;
}

}  // namespace helica
