#include <calfree/database.hpp>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>

namespace calfree {

Vec3 Cell::spread_mm() const {
  if (count < 2) return Vec3::Zero();
  return (m2 / static_cast<double>(count - 1)).cwiseSqrt();
}

Database::Database(GridSize grid) : grid_(grid) {}

namespace {
constexpr int kIndexMin = -32768, kIndexMax = 32767;  // a biased 16-bit field per index
bool packable(const Key& k) {
  for (int v : {k.ax, k.ay, k.bx, k.by})
    if (v < kIndexMin || v > kIndexMax) return false;
  return true;
}
void require_packable(const Key& k) {
  if (!packable(k))
    throw std::out_of_range("database key (" + std::to_string(k.ax) + ", " + std::to_string(k.ay) +
                            ", " + std::to_string(k.bx) + ", " + std::to_string(k.by) +
                            ") has an index outside [-32768, 32767]");
}
}  // namespace

// Each index is stored as a biased 16-bit field, so the packed order is the key order.
std::uint64_t Database::pack(const Key& k) {
  auto f = [](int v) { return static_cast<std::uint64_t>(static_cast<std::uint16_t>(v + 32768)); };
  return (f(k.ax) << 48) | (f(k.ay) << 32) | (f(k.bx) << 16) | f(k.by);
}

Key Database::unpack(std::uint64_t p) {
  auto f = [](std::uint64_t v) { return static_cast<int>(v & 0xffff) - 32768; };
  return Key{f(p >> 48), f(p >> 32), f(p >> 16), f(p)};
}

std::int64_t Database::samples() const {
  std::int64_t n = 0;
  for (const auto& [k, c] : cells_) n += c.count;
  return n;
}

const Cell* Database::find(const Key& key) const {
  if (!packable(key)) return nullptr;  // such a key cannot have been stored
  auto it = cells_.find(pack(key));
  return it == cells_.end() ? nullptr : &it->second;
}

std::optional<Neighbour> Database::nearest(const Key& key, int window) const {
  if (const Cell* c = find(key)) return Neighbour{key, *c, 0.0};
  if (window <= 0 || cells_.empty()) return std::nullopt;
  std::optional<Neighbour> best;
  std::int64_t best_d2 = std::numeric_limits<std::int64_t>::max();
  // in 64 bits: the query may be any int, however far from every stored key
  auto consider = [&](const Key& k, const Cell& c) {
    const std::int64_t dax = std::int64_t{k.ax} - key.ax, day = std::int64_t{k.ay} - key.ay,
                       dbx = std::int64_t{k.bx} - key.bx, dby = std::int64_t{k.by} - key.by;
    if (std::max({std::abs(dax), std::abs(day), std::abs(dbx), std::abs(dby)}) > window) return;
    const std::int64_t d2 = dax * dax + day * day + dbx * dbx + dby * dby;
    // nearest first; among equally near keys the smallest key, so the answer is deterministic
    if (d2 < best_d2 || (d2 == best_d2 && k < best->key)) {
      best_d2 = d2;
      best = Neighbour{k, c, std::sqrt(static_cast<double>(d2))};
    }
  };
  const std::int64_t side = 2 * static_cast<std::int64_t>(window) + 1;
  if (window > 50 || !packable(key) ||
      static_cast<std::int64_t>(cells_.size()) < side * side * side * side) {
    // a sparse table: scanning its cells is cheaper than probing the (2w+1)^4 keys of the window;
    // a key outside the storable range: probing around it could overflow int
    for (const auto& [packed, c] : cells_) consider(unpack(packed), c);
    return best;
  }
  for (int dax = -window; dax <= window; ++dax)
    for (int day = -window; day <= window; ++day)
      for (int dbx = -window; dbx <= window; ++dbx)
        for (int dby = -window; dby <= window; ++dby) {
          const Key k{key.ax + dax, key.ay + day, key.bx + dbx, key.by + dby};
          if (const Cell* c = find(k)) consider(k, *c);
        }
  return best;
}

Cell Database::pooled(const Key& key, int max_ring, std::int64_t wanted, int& cells) const {
  // the key's own cell, then every cell within 1, 2, ... of it (key order), until enough samples
  Cell pool;
  cells = 0;
  if (const Cell* own = find(key)) pool = *own, cells = 1;
  for (int ring = 1; ring <= max_ring && pool.fit_count < wanted; ++ring) {
    pool = Cell{};
    cells = 0;
    for (int dax = -ring; dax <= ring; ++dax)
      for (int day = -ring; day <= ring; ++day)
        for (int dbx = -ring; dbx <= ring; ++dbx)
          for (int dby = -ring; dby <= ring; ++dby) {
            const Key k{key.ax + dax, key.ay + day, key.bx + dbx, key.by + dby};
            if (!packable(k)) continue;
            if (const Cell* c = find(k); c && c->fit_count > 0) merge_cell(pool, *c), ++cells;
          }
  }
  return pool;
}

std::optional<Answer> Database::answer(const Key& key, const Vec4& offsets_px, int window) const {
  const std::optional<Neighbour> near = nearest(key, window);
  if (!near) return std::nullopt;
  Answer a;
  a.deviation_mm = near->cell.mean_mm;
  a.key = near->key;
  a.distance = near->distance;
  a.samples = near->cell.count;
  a.cells = 1;
  const AnswerOptions& o = answer_options_;
  if (o.mode == AnswerOptions::Mode::Mean || !offsets_px.allFinite() || !packable(key)) return a;

  int cells = 0;
  const Cell pool = pooled(key, std::min(window, 2), o.min_fit_samples, cells);
  Mat34 slopes;
  if (!fit_affine(pool, o, slopes)) return a;
  const Vec3 d = pool.fit_mm + slopes * (offsets_px - pool.fit_px);
  if (!d.allFinite()) return a;
  a.deviation_mm = d;
  a.affine = true;
  a.samples = pool.fit_count;
  a.cells = cells;
  return a;
}

bool fit_affine(const Cell& c, const AnswerOptions& o, Mat34& slopes) {
  if (c.fit_count < std::max<std::int64_t>(o.min_fit_samples, 1)) return false;
  const double n = static_cast<double>(c.fit_count);
  const Mat4 cpp = c.fit_pp / n + o.ridge_px2 * Mat4::Identity();
  const Eigen::SelfAdjointEigenSolver<Mat4> eig(cpp, Eigen::EigenvaluesOnly);
  if (eig.info() != Eigen::Success) return false;
  const double lo = eig.eigenvalues().minCoeff(), hi = eig.eigenvalues().maxCoeff();
  if (!(lo > 0) || !(hi / lo <= o.max_condition)) return false;
  // B^T = C_pp^-1 C_pd: the least-squares slopes of d on p
  slopes = cpp.ldlt().solve(c.fit_pd / n).transpose();
  return slopes.allFinite();
}

void Database::add(const Sample& s, std::int64_t stamp) {
  require_packable(s.key);
  Cell& c = cells_[pack(s.key)];
  const double n = static_cast<double>(++c.count);
  const Vec3 delta = s.deviation_mm - c.mean_mm;
  c.mean_mm += delta / n;
  c.m2 += delta.cwiseProduct(s.deviation_mm - c.mean_mm);
  c.best_J = c.count == 1 ? s.final_J : std::min(c.best_J, s.final_J);
  c.updated = std::max(c.updated, stamp);
  if (!s.has_offsets) return;
  // Welford's update of the means and co-moments of (p, d)
  const double nf = static_cast<double>(++c.fit_count);
  const Vec4 dp = s.offsets_px - c.fit_px;
  c.fit_px += dp / nf;
  c.fit_mm += (s.deviation_mm - c.fit_mm) / nf;
  c.fit_pp += dp * (s.offsets_px - c.fit_px).transpose();
  // exactly symmetric, as the file stores it (the outer product of two vectors is not)
  c.fit_pp.triangularView<Eigen::StrictlyLower>() = c.fit_pp.transpose();
  c.fit_pd += dp * (s.deviation_mm - c.fit_mm).transpose();
}

void merge_cell(Cell& c, const Cell& o) {
  if (o.count <= 0) return;  // an empty cell carries nothing to merge
  if (c.count <= 0) {
    c = o;
    return;
  }
  // Chan et al.'s pairwise combination of means and sums of squares
  const double na = static_cast<double>(c.count), nb = static_cast<double>(o.count);
  const double n = na + nb;
  const Vec3 delta = o.mean_mm - c.mean_mm;
  c.mean_mm += delta * (nb / n);
  c.m2 += o.m2 + delta.cwiseProduct(delta) * (na * nb / n);
  c.count += o.count;
  c.best_J = std::min(c.best_J, o.best_J);
  c.updated = std::max(c.updated, o.updated);
  if (o.fit_count <= 0) return;
  if (c.fit_count <= 0) {
    c.fit_count = o.fit_count;
    c.fit_px = o.fit_px;
    c.fit_mm = o.fit_mm;
    c.fit_pp = o.fit_pp;
    c.fit_pd = o.fit_pd;
    return;
  }
  const double fa = static_cast<double>(c.fit_count), fb = static_cast<double>(o.fit_count);
  const double f = fa + fb;
  const Vec4 dp = o.fit_px - c.fit_px;
  const Vec3 dd = o.fit_mm - c.fit_mm;
  c.fit_px += dp * (fb / f);
  c.fit_mm += dd * (fb / f);
  c.fit_pp += o.fit_pp + dp * dp.transpose() * (fa * fb / f);
  c.fit_pd += o.fit_pd + dp * dd.transpose() * (fa * fb / f);
  c.fit_count += o.fit_count;
}

void Database::merge(const Database& other) {
  if (other.grid_.rows != grid_.rows || other.grid_.cols != grid_.cols)
    throw std::invalid_argument("cannot merge a database of a " + std::to_string(other.grid_.rows) +
                                " x " + std::to_string(other.grid_.cols) + " grid into one of a " +
                                std::to_string(grid_.rows) + " x " + std::to_string(grid_.cols) +
                                " grid");
  for (const auto& [packed, o] : other.cells_) {
    if (o.count <= 0) continue;  // an empty cell carries nothing to merge
    merge_cell(cells_[packed], o);
  }
}

void Database::put(const Key& key, const Cell& cell) {
  require_packable(key);
  cells_[pack(key)] = cell;
}

std::vector<std::pair<Key, Cell>> Database::sorted() const {
  std::vector<std::pair<std::uint64_t, const Cell*>> order;
  order.reserve(cells_.size());
  for (const auto& [p, c] : cells_) order.emplace_back(p, &c);
  std::sort(order.begin(), order.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::pair<Key, Cell>> out;
  out.reserve(order.size());
  for (const auto& [p, c] : order) out.emplace_back(unpack(p), *c);
  return out;
}

std::int64_t Database::key_space() const {
  const std::int64_t per_camera = static_cast<std::int64_t>(grid_.rows) * grid_.cols;
  return per_camera * per_camera;
}

}  // namespace calfree
