// The parts of Ranks that do not depend on MPI: the error mapping, the agreement built on the
// collectives, the single process, and reading the launcher's environment.
#include <calfree/engine/loader.hpp>
#include <calfree/engine/ranks.hpp>
#include <calfree/learning/database_file.hpp>
#include <calfree/types.hpp>

#include "wire.hpp"

#include <cstdlib>
#include <string>

namespace calfree::engine {

ErrorExit error_exit(const std::exception_ptr& error) {
  try {
    std::rethrow_exception(error);
  } catch (const RankFailed& e) {
    return {e.code(), e.what()};
  } catch (const ConfigError& e) {
    return {2, e.what()};
  } catch (const PluginError& e) {
    return {2, e.what()};
  } catch (const DatabaseRefused& e) {
    return {2, e.what()};
  } catch (const std::exception& e) {
    return {1, std::string("calfree: error: ") + e.what()};
  } catch (...) {
    return {1, "calfree: error: unknown exception"};
  }
}

void Ranks::agree(const std::function<void()>& step) {
  std::exception_ptr error;
  try {
    step();
  } catch (...) {
    error = std::current_exception();
  }
  if (size() == 1) {
    if (error) std::rethrow_exception(error);
    return;
  }
  if (max_over_ranks(error ? 1 : 0) == 0) return;
  // every rank's verdict reaches rank 0, which picks the lowest failing rank's and tells the
  // others the exit code
  wire::Writer mine;
  const ErrorExit e = error ? error_exit(error) : ErrorExit{};
  mine.pod(e.code);
  mine.text(e.text);
  const auto all = gather(mine.bytes());
  ErrorExit first;
  int first_rank = -1;
  if (lead()) {
    for (std::size_t r = 0; r < all.size() && first_rank < 0; ++r) {
      wire::Reader in(all[r]);
      const int code = in.pod<int>();
      std::string text = in.text();
      if (code != 0) first = {code, std::move(text)}, first_rank = static_cast<int>(r);
    }
  }
  wire::Writer verdict;
  verdict.pod(first.code);
  std::vector<char> bytes = verdict.bytes();
  broadcast(bytes);
  const int code = wire::Reader(bytes).pod<int>();
  if (!lead()) throw RanksStopped(code);
  if (error) std::rethrow_exception(error);
  throw RankFailed(first.code, "rank " + std::to_string(first_rank) + ": " + first.text);
}

namespace {

class SingleProcess final : public Ranks {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  void broadcast(std::vector<char>&) override {}
  std::vector<std::vector<char>> gather(const std::vector<char>& bytes) override { return {bytes}; }
  int max_over_ranks(int value) override { return value; }
  void send(int, std::vector<char>) override {
    throw std::logic_error("a single process has no other rank to send to");
  }
  std::optional<std::pair<int, std::vector<char>>> receive(int, int) override {
    return std::nullopt;
  }
};

}  // namespace

std::unique_ptr<Ranks> single_process() { return std::make_unique<SingleProcess>(); }

int launched_ranks() {
  // Open MPI, then MPICH / Hydra and Slurm's PMI
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"}) {
    if (const char* v = std::getenv(name)) {
      try {
        return std::stoi(v);
      } catch (const std::exception&) {
        return 0;
      }
    }
  }
  return 0;
}

}  // namespace calfree::engine
