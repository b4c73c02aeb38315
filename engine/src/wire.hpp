// The bytes the ranks of a pretraining run send each other (engine/ranks.hpp): plain values in
// this machine's byte order, which every rank of one MPI launch shares, strings and vectors
// prefixed by their length. Doubles travel as their bits, so every rank holds exactly rank 0's
// numbers.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace calfree::engine::wire {

class Writer {
 public:
  template <class T>
  void pod(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const char*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  template <class Derived>
  void matrix(const Eigen::MatrixBase<Derived>& m) {
    for (Eigen::Index i = 0; i < m.size(); ++i) pod(static_cast<double>(m.derived()(i)));
  }
  void text(const std::string& s) {
    pod(static_cast<std::uint64_t>(s.size()));
    bytes_.insert(bytes_.end(), s.begin(), s.end());
  }
  const std::vector<char>& bytes() const { return bytes_; }
  std::vector<char>& bytes() { return bytes_; }

 private:
  std::vector<char> bytes_;
};

class Reader {
 public:
  explicit Reader(const std::vector<char>& bytes) : bytes_(bytes) {}
  template <class T>
  T pod() {
    static_assert(std::is_trivially_copyable_v<T>);
    T v;
    std::memcpy(&v, take(sizeof(T)), sizeof(T));
    return v;
  }
  template <class Derived>
  void matrix(Eigen::MatrixBase<Derived>& m) {
    for (Eigen::Index i = 0; i < m.size(); ++i) m.derived()(i) = pod<double>();
  }
  std::string text() {
    const auto n = pod<std::uint64_t>();
    const char* p = take(n);
    return std::string(p, n);
  }
  // A count of items of at least `item_bytes` each that the rest of the message can hold.
  std::size_t count(std::size_t item_bytes) {
    const auto n = pod<std::uint32_t>();
    if (n > (bytes_.size() - at_) / item_bytes)
      throw std::runtime_error("a message between the ranks counts " + std::to_string(n) +
                               " items it cannot hold");
    return n;
  }
  // A message read to its end has no bytes left: more means the two sides disagree on its fields.
  void expect_end() const {
    if (at_ != bytes_.size())
      throw std::runtime_error("a message between the ranks has " +
                               std::to_string(bytes_.size() - at_) + " bytes more than its fields");
  }

 private:
  const char* take(std::size_t n) {
    if (n > bytes_.size() - at_)
      throw std::runtime_error("a message between the ranks ended early (" +
                               std::to_string(bytes_.size()) + " bytes)");
    const char* p = bytes_.data() + at_;
    at_ += n;
    return p;
  }
  const std::vector<char>& bytes_;
  std::size_t at_ = 0;
};

}  // namespace calfree::engine::wire
