#include "messages.hpp"

namespace calfree::engine::messages {

void put(wire::Writer& w, const Key& k) {
  for (int v : {k.ax, k.ay, k.bx, k.by}) w.pod(static_cast<std::int32_t>(v));
}

Key get_key(wire::Reader& r) {
  Key k;
  for (int* v : {&k.ax, &k.ay, &k.bx, &k.by}) *v = r.pod<std::int32_t>();
  return k;
}

void put(wire::Writer& w, const Cell& c) {
  w.matrix(c.mean_mm);
  w.matrix(c.m2);
  w.pod(c.count);
  w.pod(c.best_J);
  w.pod(c.updated);
  w.pod(c.fit_count);
  w.matrix(c.fit_px);
  w.matrix(c.fit_mm);
  w.matrix(c.fit_pp);
  w.matrix(c.fit_pd);
}

Cell get_cell(wire::Reader& r) {
  Cell c;
  r.matrix(c.mean_mm);
  r.matrix(c.m2);
  c.count = r.pod<std::int64_t>();
  c.best_J = r.pod<double>();
  c.updated = r.pod<std::int64_t>();
  c.fit_count = r.pod<std::int64_t>();
  r.matrix(c.fit_px);
  r.matrix(c.fit_mm);
  r.matrix(c.fit_pp);
  r.matrix(c.fit_pd);
  return c;
}

namespace {

void put_sample(wire::Writer& w, const Sample& s) {
  put(w, s.key);
  w.matrix(s.deviation_mm);
  w.pod(s.final_J);
  w.matrix(s.offsets_px);
  w.pod(s.has_offsets);
}

Sample get_sample(wire::Reader& r) {
  Sample s;
  s.key = get_key(r);
  r.matrix(s.deviation_mm);
  s.final_J = r.pod<double>();
  r.matrix(s.offsets_px);
  s.has_offsets = r.pod<bool>();
  return s;
}

void put_step(wire::Writer& w, const TraceStep& t) {
  w.pod(t.index);
  w.pod(t.time_s);
  w.matrix(t.tip_mm);
  w.pod(t.complete);
  w.pod(t.J);
  put(w, t.key);
  w.matrix(t.offsets_px);
  w.pod(t.target_radius_px);
  w.pod(t.move_status);
  w.text(t.action);
}

TraceStep get_step(wire::Reader& r) {
  TraceStep t;
  t.index = r.pod<int>();
  t.time_s = r.pod<double>();
  r.matrix(t.tip_mm);
  t.complete = r.pod<bool>();
  t.J = r.pod<double>();
  t.key = get_key(r);
  r.matrix(t.offsets_px);
  t.target_radius_px = r.pod<double>();
  t.move_status = r.pod<MoveStatus>();
  t.action = r.text();
  return t;
}

}  // namespace

void put(wire::Writer& w, const EpisodeRun& run, bool trace) {
  const EpisodeResult& e = run.result;
  w.pod(e.pattern);
  w.pod(e.success);
  w.pod(e.moves);
  w.pod(e.observations);
  w.pod(e.final_J);
  w.matrix(e.deviation_mm);
  w.pod(e.tip_error_mm);
  w.pod(e.first_move);
  w.pod(e.db_moves);
  w.pod(e.db_moves_limited);
  w.pod(static_cast<std::uint32_t>(e.samples.size()));
  for (const Sample& s : e.samples) put_sample(w, s);
  w.text(e.message);
  w.pod(run.failed);
  w.text(run.robot_fault);
  w.pod(run.target.has_value());
  if (run.target) w.matrix(*run.target);
  w.pod(static_cast<std::uint32_t>(trace ? run.trace.size() : 0));
  if (trace)
    for (const TraceStep& t : run.trace) put_step(w, t);
}

EpisodeRun get_run(wire::Reader& r) {
  EpisodeRun run;
  EpisodeResult& e = run.result;
  e.pattern = r.pod<Pattern>();
  e.success = r.pod<bool>();
  e.moves = r.pod<int>();
  e.observations = r.pod<int>();
  e.final_J = r.pod<double>();
  r.matrix(e.deviation_mm);
  e.tip_error_mm = r.pod<double>();
  e.first_move = r.pod<FirstMove>();
  e.db_moves = r.pod<int>();
  e.db_moves_limited = r.pod<int>();
  e.samples.resize(r.count(sizeof(std::int32_t) * 4));
  for (Sample& s : e.samples) s = get_sample(r);
  e.message = r.text();
  run.failed = r.pod<bool>();
  run.robot_fault = r.text();
  if (r.pod<bool>()) {
    Vec3 t;
    r.matrix(t);
    run.target = t;
  }
  run.trace.resize(r.count(sizeof(int)));
  for (TraceStep& t : run.trace) t = get_step(r);
  return run;
}

}  // namespace calfree::engine::messages
