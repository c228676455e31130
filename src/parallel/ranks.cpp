#include "parallel/ranks.hpp"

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
  if (started_mpi_) MPI_Finalize();
#endif
}

void Ranks::barrier() const {
#if defined(HELICA_WITH_MPI)
  if (started_mpi_) check(MPI_Barrier(MPI_COMM_WORLD), "MPI_Barrier");
#endif
}

bool Ranks::any(bool mine) const {
#if defined(HELICA_WITH_MPI)
  if (started_mpi_) {
    int in = mine ? 1 : 0, out = 0;
    check(MPI_Allreduce(&in, &out, 1, MPI_INT, MPI_LOR, MPI_COMM_WORLD), "MPI_Allreduce");
    return out != 0;
  }
#endif
  return mine;
}

std::vector<std::string> Ranks::gather(const std::string& mine) const {
#if defined(HELICA_WITH_MPI)
  if (started_mpi_) {
    const long long n = static_cast<long long>(mine.size());
    std::vector<long long> sizes(root() ? static_cast<std::size_t>(size_) : 0);
    check(MPI_Gather(&n, 1, MPI_LONG_LONG, sizes.data(), 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD), "MPI_Gather");
    Layout at = layout(sizes);
    check(MPI_Gatherv(mine.data(), static_cast<int>(n), MPI_CHAR, at.all.data(), at.counts.data(), at.offsets.data(),
                      MPI_CHAR, 0, MPI_COMM_WORLD),
          "MPI_Gatherv");
    return at.pieces();
  }
#endif
  return {mine};
}

std::vector<std::string> Ranks::all_gather(const std::string& mine) const {
#if defined(HELICA_WITH_MPI)
  if (started_mpi_) {
    const long long n = static_cast<long long>(mine.size());
    std::vector<long long> sizes(static_cast<std::size_t>(size_));
    check(MPI_Allgather(&n, 1, MPI_LONG_LONG, sizes.data(), 1, MPI_LONG_LONG, MPI_COMM_WORLD), "MPI_Allgather");
    Layout at = layout(sizes);
    check(MPI_Allgatherv(mine.data(), static_cast<int>(n), MPI_CHAR, at.all.data(), at.counts.data(),
                         at.offsets.data(), MPI_CHAR, MPI_COMM_WORLD),
          "MPI_Allgatherv");
    return at.pieces();
  }
#endif
  return {mine};
}

}  // namespace helica
