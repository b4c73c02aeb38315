// Ranks over MPI's world communicator (Open MPI from Debian; any MPI-3 library would do). One
// thread at a time calls MPI (MPI_THREAD_SERIALIZED): the one that made the object, or, while
// rank 0's own episodes run on it, the thread that hands out the batch (pretrain.cpp's
// run_batch); TBB's workers never do.
#include <calfree/engine/ranks.hpp>
#include <calfree/types.hpp>

#ifdef CALFREE_HAVE_MPI
#define OMPI_SKIP_MPICXX 1   // the C API only; Open MPI's C++ bindings are deprecated
#define MPICH_SKIP_MPICXX 1  // the same for MPICH
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <deque>
#include <string>
#include <thread>
#endif

namespace calfree::engine {

#ifdef CALFREE_HAVE_MPI

bool mpi_built() { return true; }

namespace {

// MPI counts are int: a message over 2 GiB is refused rather than cut.
int count_of(std::size_t n) {
  if (n > static_cast<std::size_t>(INT_MAX))
    throw std::runtime_error("a message between the ranks of " + std::to_string(n) +
                             " bytes is over MPI's 2 GiB per call");
  return static_cast<int>(n);
}

void check(int status, const char* call) {
  if (status == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(status, text, &len);
  throw std::runtime_error(std::string(call) + ": " +
                           std::string(text, static_cast<std::size_t>(len)));
}

class MpiWorld final : public Ranks {
  static constexpr int kTag = 7;  // the point-to-point messages; collectives have their own

 public:
  MpiWorld() {
    int initialised = 0;
    MPI_Initialized(&initialised);
    if (initialised) throw ConfigError("--mpi: MPI is already initialised in this process");
    int provided = 0;
    check(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_SERIALIZED, &provided), "MPI_Init_thread");
    if (provided < MPI_THREAD_SERIALIZED) {
      MPI_Finalize();
      throw ConfigError(
          "--mpi: this MPI library does not support MPI_THREAD_SERIALIZED (rank 0 hands out "
          "episodes from a second thread)");
    }
    // errors come back as codes (and exceptions here) instead of aborting the job unseen
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
  }
  ~MpiWorld() override {
    // sends still in flight (a run ended by an error between two collectives) are delivered or
    // fail before MPI ends; their buffers live until then
    for (auto& s : sending_) MPI_Wait(&s.request, MPI_STATUS_IGNORE);
    MPI_Finalize();
  }
  MpiWorld(const MpiWorld&) = delete;
  MpiWorld& operator=(const MpiWorld&) = delete;

  int rank() const override { return rank_; }
  int size() const override { return size_; }

  void broadcast(std::vector<char>& bytes) override {
    auto n = static_cast<std::uint64_t>(bytes.size());
    finish_sends();
    check(MPI_Bcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD), "MPI_Bcast");
    bytes.resize(n);
    check(MPI_Bcast(bytes.data(), count_of(n), MPI_BYTE, 0, MPI_COMM_WORLD), "MPI_Bcast");
    if (lead()) bytes_from_lead_ += static_cast<std::int64_t>(n);
  }

  std::vector<std::vector<char>> gather(const std::vector<char>& bytes) override {
    finish_sends();
    const int mine = count_of(bytes.size());
    std::vector<int> counts(lead() ? static_cast<std::size_t>(size_) : 0);
    check(MPI_Gather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD),
          "MPI_Gather");
    std::vector<int> offsets(counts.size());
    std::size_t total = 0;
    for (std::size_t r = 0; r < counts.size(); ++r) {
      offsets[r] = count_of(total);
      total += static_cast<std::size_t>(counts[r]);
    }
    std::vector<char> all(total);
    check(MPI_Gatherv(bytes.data(), mine, MPI_BYTE, all.data(), counts.data(), offsets.data(),
                      MPI_BYTE, 0, MPI_COMM_WORLD),
          "MPI_Gatherv");
    std::vector<std::vector<char>> out;
    for (std::size_t r = 0; r < counts.size(); ++r) {
      const auto* first = all.data() + offsets[r];
      out.emplace_back(first, first + counts[r]);
      if (r != 0) bytes_to_lead_ += counts[r];
    }
    return out;
  }

  void send(int to, std::vector<char> bytes) override {
    reap();
    auto& s = sending_.emplace_back(Sending{MPI_REQUEST_NULL, std::move(bytes)});
    check(MPI_Isend(s.bytes.data(), count_of(s.bytes.size()), MPI_BYTE, to, kTag, MPI_COMM_WORLD,
                    &s.request),
          "MPI_Isend");
  }

  std::optional<std::pair<int, std::vector<char>>> receive(int wait_us, int nap_us) override {
    // MPI's blocking receive spins on its core; this one probes, then sleeps the caller's nap.
    // (Naps from 20 us doubling up to it woke rank 0's hand-out thread up to 7 times in the
    // first 2.5 ms after each message, on a worker's core: 2 ranks x 1, paired, 3395 against
    // 3441 episodes/s.)
    const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(wait_us);
    const auto nap = std::min(std::chrono::microseconds(std::max(1, nap_us)),
                              std::chrono::microseconds(std::max(1, wait_us)));
    for (;;) {
      reap();
      int flag = 0;
      MPI_Status status;
      check(MPI_Iprobe(MPI_ANY_SOURCE, kTag, MPI_COMM_WORLD, &flag, &status), "MPI_Iprobe");
      if (flag) {
        int n = 0;
        MPI_Get_count(&status, MPI_BYTE, &n);
        std::vector<char> bytes(static_cast<std::size_t>(n));
        check(MPI_Recv(bytes.data(), n, MPI_BYTE, status.MPI_SOURCE, kTag, MPI_COMM_WORLD,
                       MPI_STATUS_IGNORE),
              "MPI_Recv");
        if (lead()) bytes_to_lead_ += n;
        return std::pair{status.MPI_SOURCE, std::move(bytes)};
      }
      if (std::chrono::steady_clock::now() >= until) return std::nullopt;
      std::this_thread::sleep_for(nap);
    }
  }

  int max_over_ranks(int value) override {
    finish_sends();
    int out = 0;
    check(MPI_Allreduce(&value, &out, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD), "MPI_Allreduce");
    return out;
  }

 private:
  // a send in flight and the bytes it reads from, in the order sent
  struct Sending {
    MPI_Request request;
    std::vector<char> bytes;
  };
  // drops the sends delivered so far, from the oldest
  void reap() {
    while (!sending_.empty()) {
      int done = 0;
      check(MPI_Test(&sending_.front().request, &done, MPI_STATUS_IGNORE), "MPI_Test");
      if (!done) return;
      sending_.pop_front();
    }
  }
  void finish_sends() {
    for (auto& s : sending_) check(MPI_Wait(&s.request, MPI_STATUS_IGNORE), "MPI_Wait");
    sending_.clear();
  }
  int rank_ = 0, size_ = 1;
  std::deque<Sending> sending_;  // a deque: MPI holds the address of each request
};

}  // namespace

std::unique_ptr<Ranks> mpi_world() { return std::make_unique<MpiWorld>(); }

#else

bool mpi_built() { return false; }

std::unique_ptr<Ranks> mpi_world() {
  throw ConfigError(
      "--mpi: this calfree was built without MPI; install Open MPI (scripts/install-deps.sh "
      "installs libopenmpi-dev and openmpi-bin) and configure the build again");
}

#endif

}  // namespace calfree::engine
