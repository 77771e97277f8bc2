#include "io/checkpoint.hpp"

#include <cstring>
#include <fstream>
#include <stdexcept>

#include "io/atomic_file.hpp"

namespace shoal::io {

namespace {
constexpr char kMagic[8] = {'S', 'H', 'O', 'A', 'L', 'C', 'K', '1'};

template <class T>
void put(std::ofstream& out, const T& v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <class T>
T get(std::ifstream& in, const std::string& path) {
  T v;
  if (!in.read(reinterpret_cast<char*>(&v), sizeof(T))) throw std::runtime_error("shoal::io: truncated checkpoint " + path);
  return v;
}
}  // namespace

const std::vector<double>& Checkpoint::array(const std::string& key) const {
  const auto it = reals.find(key);
  if (it == reals.end()) throw std::runtime_error("shoal::io: checkpoint has no '" + key + "'");
  return it->second;
}

const std::vector<std::int64_t>& Checkpoint::int_array(const std::string& key) const {
  const auto it = ints.find(key);
  if (it == ints.end()) throw std::runtime_error("shoal::io: checkpoint has no '" + key + "'");
  return it->second;
}

void write_checkpoint(const std::string& path, const Checkpoint& c) {
  const std::string tmp = temporary_path_for(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("shoal::io: cannot write " + tmp);
    out.write(kMagic, sizeof kMagic);
    put<std::uint64_t>(out, c.reals.size() + c.ints.size());
    auto header = [&](char type, const std::string& name, std::uint64_t count) {
      put(out, type);
      put<std::uint32_t>(out, static_cast<std::uint32_t>(name.size()));
      out.write(name.data(), static_cast<std::streamsize>(name.size()));
      put(out, count);
    };
    for (const auto& [name, data] : c.reals) {
      header('d', name, data.size());
      out.write(reinterpret_cast<const char*>(data.data()), static_cast<std::streamsize>(data.size() * sizeof(double)));
    }
    for (const auto& [name, data] : c.ints) {
      header('i', name, data.size());
      out.write(reinterpret_cast<const char*>(data.data()),
                static_cast<std::streamsize>(data.size() * sizeof(std::int64_t)));
    }
    out.flush();
    if (!out) throw std::runtime_error("shoal::io: cannot write " + tmp);
  }
  commit_file(tmp, path);
}

Checkpoint read_checkpoint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("shoal::io: cannot open checkpoint " + path);
  char magic[8];
  if (!in.read(magic, sizeof magic) || std::memcmp(magic, kMagic, sizeof magic) != 0)
    throw std::runtime_error("shoal::io: " + path + " is not a shoal checkpoint");
  Checkpoint c;
  const auto entries = get<std::uint64_t>(in, path);
  for (std::uint64_t e = 0; e < entries; ++e) {
    const char type = get<char>(in, path);
    const auto len = get<std::uint32_t>(in, path);
    std::string name(len, '\0');
    if (!in.read(name.data(), len)) throw std::runtime_error("shoal::io: truncated checkpoint " + path);
    const auto count = get<std::uint64_t>(in, path);
    if (type == 'd') {
      auto& v = c.reals[name];
      v.resize(count);
      if (!in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(count * sizeof(double))))
        throw std::runtime_error("shoal::io: truncated checkpoint " + path);
    } else if (type == 'i') {
      auto& v = c.ints[name];
      v.resize(count);
      if (!in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(count * sizeof(std::int64_t))))
        throw std::runtime_error("shoal::io: truncated checkpoint " + path);
    } else {
      throw std::runtime_error("shoal::io: corrupt checkpoint " + path);
    }
  }
  return c;
}

}  // namespace shoal::io
