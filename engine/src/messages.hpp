// What the ranks of a pretraining run send each other (engine/ranks.hpp), field by field: the
// episodes each rank ran (to rank 0), the database cells each batch changed (from rank 0).
#pragma once

#include "wire.hpp"

#include <calfree/database.hpp>
#include <calfree/engine/episode.hpp>

namespace calfree::engine::messages {

void put(wire::Writer& w, const Key& k);
Key get_key(wire::Reader& r);
void put(wire::Writer& w, const Cell& c);
Cell get_cell(wire::Reader& r);
// An episode's outcome; its trace only with `trace` (the pretraining report's examples), which
// every batch's records leave out.
void put(wire::Writer& w, const EpisodeRun& run, bool trace);
EpisodeRun get_run(wire::Reader& r);

}  // namespace calfree::engine::messages
