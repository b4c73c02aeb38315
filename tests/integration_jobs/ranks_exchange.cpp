// Two ranks each send the other 1 MiB through Ranks::send, then receive: with a send that waited
// for its receiver (MPI_Send's rendezvous for large messages) both would wait in send forever.
// Run by Mpi.SendsReturnBeforeTheReceiverTakesThem (mpi_test.cpp) under mpirun -np 2; exit 0
// when each rank got the other's bytes intact, 1 otherwise.
#include <calfree/engine/ranks.hpp>

#include <cstdio>
#include <exception>
#include <vector>

int main() {
  try {
    auto ranks = calfree::engine::mpi_world();
    if (ranks->size() != 2) {
      std::fprintf(stderr, "ranks_exchange: wants 2 ranks, has %d\n", ranks->size());
      return 1;
    }
    const int other = 1 - ranks->rank();
    ranks->send(other, std::vector<char>(1 << 20, static_cast<char>('a' + ranks->rank())));
    const auto got = ranks->receive(60'000'000, 1000);
    const bool intact = got && got->first == other && got->second.size() == (1u << 20) &&
                        got->second.front() == 'a' + other && got->second.back() == 'a' + other;
    if (!intact)
      std::fprintf(stderr, "rank %d: the other rank's bytes did not come intact\n", ranks->rank());
    // a collective after the sends: every send is delivered before it
    return ranks->max_over_ranks(intact ? 0 : 1);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ranks_exchange: %s\n", e.what());
    return 1;
  }
}
