// The processes of one pretraining run. One process is rank 0 of 1 and sends nothing. Under
// `mpirun -np N calfree pretrain --mpi` they are MPI's world communicator (engine/src/
// ranks_mpi.cpp; docs/scale-out.md): every rank runs its share of each batch's episodes, rank 0
// alone owns the database file, merges, commits and sends every rank what the next batch reads.
#pragma once

#include <cstdint>
#include <exception>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace calfree::engine {

// How an error ends the program: its exit code and the one line that says why. Bad input
// (ConfigError, PluginError, DatabaseRefused) is 2 with its own message; anything else is 1,
// "calfree: error: ...". main() and the ranks' agreement use the same mapping.
struct ErrorExit {
  int code = 0;
  std::string text;
};
ErrorExit error_exit(const std::exception_ptr& error);

// Rank 0's report of an error another rank raised: "rank K: <its line>", with its exit code.
class RankFailed : public std::runtime_error {
 public:
  RankFailed(int code, const std::string& text) : std::runtime_error(text), code_(code) {}
  int code() const { return code_; }

 private:
  int code_;
};

// Thrown on ranks other than 0 when the run ends in an error: rank 0 prints it, the others exit
// with its code and print nothing.
class RanksStopped : public std::runtime_error {
 public:
  explicit RanksStopped(int code) : std::runtime_error("stopped with rank 0"), code_(code) {}
  int code() const { return code_; }

 private:
  int code_;
};

class Ranks {
 public:
  virtual ~Ranks() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  bool lead() const { return rank() == 0; }

  // Collective: rank 0's bytes replace every other rank's.
  virtual void broadcast(std::vector<char>& bytes) = 0;
  // Collective: every rank's bytes, in rank order, at rank 0 (empty elsewhere).
  virtual std::vector<std::vector<char>> gather(const std::vector<char>& bytes) = 0;
  // Collective: the largest of every rank's value, on every rank.
  virtual int max_over_ranks(int value) = 0;
  // Point to point, for rank 0 handing out a batch's episodes as the ranks ask for them: `bytes`
  // to rank `to`, and the next message from any rank, or nullopt when none came within
  // `wait_us`. send() returns at once and the bytes go in the background, in the order sent
  // (a large message waits for the receiver to take it: a blocking send would keep the sender's
  // workers idle until then); every collective first waits until they are all delivered.
  // receive() polls: it probes at once, then sleeps `nap_us` (at least 1 us) between probes,
  // so a rank whose workers are busy leaves them its cores.
  virtual void send(int to, std::vector<char> bytes) = 0;
  virtual std::optional<std::pair<int, std::vector<char>>> receive(int wait_us, int nap_us) = 0;

  // Collective: runs `step` here and agrees with the other ranks on how it went, so no rank
  // waits for one that has thrown. When every rank's step returned, so does this. Otherwise
  // rank 0 throws its own exception if it raised one, else RankFailed with the lowest failing
  // rank's line; the other ranks throw RanksStopped with the same exit code.
  void agree(const std::function<void()>& step);

  // Payload bytes that reached rank 0 from the other ranks, and that rank 0 broadcast (counted
  // once per broadcast, not per receiver), since the start.
  std::int64_t bytes_to_lead() const { return bytes_to_lead_; }
  std::int64_t bytes_from_lead() const { return bytes_from_lead_; }

 protected:
  std::int64_t bytes_to_lead_ = 0, bytes_from_lead_ = 0;
};

// This process alone.
std::unique_ptr<Ranks> single_process();

// Whether this program was built with MPI (CMake found it; scripts/install-deps.sh installs
// OpenMPI).
bool mpi_built();

// MPI's world (MPI_Init_thread, serialized: one thread at a time talks to MPI, the calling one or
// rank 0's hand-out thread; finalised with the object). ConfigError when the program was built
// without MPI.
std::unique_ptr<Ranks> mpi_world();

// The process count of the MPI launch this process belongs to (mpirun's environment), 0 when it
// was not started by an MPI launcher. Read without initialising MPI.
int launched_ranks();

}  // namespace calfree::engine
