// Private: little-endian byte writer and bounds-checked reader for the .wmc sections.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "wm/error.hpp"

namespace wm::detail {

class ByteWriter {
public:
  std::vector<std::uint8_t> bytes;
  template <class T>
  void pod(T v) {
    static_assert(std::is_arithmetic_v<T>);
    std::uint8_t b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));  // the project builds for little-endian hosts (checked in wmc.cpp)
    bytes.insert(bytes.end(), b, b + sizeof(T));
  }
  void u8(std::uint8_t v) { bytes.push_back(v); }
  void u32(std::uint32_t v) { pod(v); }
  void u64(std::uint64_t v) { pod(v); }
  void f64(double v) { pod(v); }
  void blob(const std::uint8_t* p, std::size_t n) {
    u64(n);
    bytes.insert(bytes.end(), p, p + n);
  }
  void str(const std::string& s) { blob(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()); }
  template <class T>
  void array(const std::vector<T>& v) {
    u64(v.size());
    const auto* p = reinterpret_cast<const std::uint8_t*>(v.data());
    bytes.insert(bytes.end(), p, p + v.size() * sizeof(T));
  }
};

// Reads from [data, data+size); every read is checked against the end, and every array length
// against the bytes that remain, so a corrupt length can never cause a huge allocation.
class ByteReader {
public:
  ByteReader(const std::uint8_t* data, std::size_t size, std::string file, std::string place, std::size_t base)
      : p_(data), n_(size), file_(std::move(file)), place_(std::move(place)), base_(base) {}
  template <class T>
  T pod() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, p_ + i_, sizeof(T));
    i_ += sizeof(T);
    return v;
  }
  std::uint8_t u8() { return pod<std::uint8_t>(); }
  std::uint32_t u32() { return pod<std::uint32_t>(); }
  std::uint64_t u64() { return pod<std::uint64_t>(); }
  double f64() { return pod<double>(); }
  std::vector<std::uint8_t> blob() {
    std::uint64_t n = u64();
    need(n);
    std::vector<std::uint8_t> v(p_ + i_, p_ + i_ + n);
    i_ += n;
    return v;
  }
  std::string str() {
    auto b = blob();
    return std::string(b.begin(), b.end());
  }
  template <class T>
  std::vector<T> array() {
    std::uint64_t n = u64();
    if (n > (n_ - i_) / sizeof(T)) fail("array of " + std::to_string(n) + " elements is longer than the section");
    std::vector<T> v(n);
    if (n > 0) std::memcpy(v.data(), p_ + i_, n * sizeof(T));  // memcpy from/to null is UB even for 0 bytes
    i_ += n * sizeof(T);
    return v;
  }
  bool done() const { return i_ == n_; }
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(file_, place_ + " at byte " + std::to_string(base_ + i_), what);
  }

private:
  void need(std::uint64_t k) {
    if (k > n_ - i_) fail("section payload ends early");
  }
  const std::uint8_t* p_;
  std::size_t n_, i_ = 0;
  std::string file_, place_;
  std::size_t base_;
};

}  // namespace wm::detail
