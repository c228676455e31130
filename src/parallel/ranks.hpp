// The processes one `helica` job runs on: MPI's ranks when the program is started by an MPI
// launcher (mpirun, srun) and built with MPI, else a single rank without MPI at all.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace helica {

class Ranks {
 public:
  // One rank, no MPI (tests, builds without MPI, a program not started by a launcher).
  Ranks() = default;
  // Starts MPI (MPI_Init_thread, funnelled: OpenMP threads inside each rank, MPI calls on the
  // main thread) when this build has MPI and a launcher started the program; else one rank. A
  // build without MPI started on several processes throws helica::Error.
  Ranks(int* argc, char*** argv);
  ~Ranks();  // MPI_Finalize when this object started MPI; a group frees its communicator
  Ranks(const Ranks&) = delete;
  Ranks& operator=(const Ranks&) = delete;

  // A collective: the ranks that pass the same `group` (>= 0) form new Ranks of their own,
  // numbered in this one's order (rank groups that each run one job side by side).
  std::unique_ptr<Ranks> split(int group) const;

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool root() const { return rank_ == 0; }
  static bool built_with_mpi();

  // Collectives: every rank must call them, in the same order.
  void barrier() const;
  bool any(bool mine) const;  // whether any rank passes true
  // Rank 0 receives every rank's string, in rank order; the others receive nothing.
  std::vector<std::string> gather(const std::string& mine) const;
  // Rank 0's bytes to every rank (the others' `bytes` are replaced).
  void broadcast(std::string& bytes) const;
  // Every rank receives every rank's string, in rank order.
  std::vector<std::string> all_gather(const std::string& mine) const;
  // The bitwise or of every rank's flags.
  unsigned any_bits(unsigned mine) const;
  // Element-wise sums over the ranks (integers: exact, so the same bits in any order).
  void sum(std::vector<std::int64_t>& values) const;
  // out[r] goes to rank r; returns what each rank sent this one, in rank order. With `sizes`
  // (the byte counts each rank sends this one, known to both sides) no counts are exchanged
  // first, and only ranks with something to send or receive are contacted.
  std::vector<std::string> exchange(const std::vector<std::string>& out,
                                    const std::vector<std::size_t>* sizes = nullptr) const;

 private:
  int rank_ = 0;
  int size_ = 1;
  bool started_mpi_ = false;  // this object started MPI (and finalises it)
  bool with_mpi_ = false;     // its collectives go through MPI (a started world, or a group of one)
  bool owns_comm_ = false;    // a group: its communicator is freed with it
  int comm_ = 0;              // the communicator as a Fortran handle (keeps mpi.h out of this header)
};

}  // namespace helica
