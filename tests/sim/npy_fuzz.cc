// Fuzz target for ParseNpy: a valid layout file and hand-made headers plus
// deterministic mutations. Must never crash; accepted arrays must be
// consistent (values.size() == product(shape)).
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "embert/sim/alfred.h"
#include "embert/sim/npy.h"

namespace {

std::string Npy(const std::string& dict, const std::string& payload) {
  std::string header = dict;
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string out = "\x93NUMPY";
  out += '\x01';
  out += '\x00';
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>(header.size() >> 8);
  return out + header + payload;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> seeds = {
      Npy("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 2), }", std::string(32, '\0')),
      Npy("{'descr': '<i4', 'fortran_order': False, 'shape': (3,), }", std::string(12, '\1')),
      Npy("{'descr': '<f8', 'fortran_order': False, 'shape': (), }", std::string(8, '\0'))};
  if (argc > 1) {
    auto real = embert::sim::ReadTextFile(argv[1]);
    if (real.ok()) seeds.push_back(*real);
  }
  const char* tokens[] = {"99999999999999999999", "-1", "(", ")", ",", "'", "<f4", ">f8", "True", "0"};
  std::mt19937_64 rng(99);
  int ok = 0, bad = 0;
  for (int iter = 0; iter < 5000; ++iter) {
    std::string s = seeds[static_cast<size_t>(iter) % seeds.size()];
    const int edits = iter < static_cast<int>(seeds.size()) ? 0 : 1 + static_cast<int>(rng() % 3);
    for (int e = 0; e < edits && !s.empty(); ++e) {
      const size_t pos = rng() % s.size();
      switch (rng() % 3) {
        case 0:
          s[pos] = static_cast<char>(rng() % 256);
          break;
        case 1:
          s.resize(pos);
          break;
        default:
          s.insert(pos, tokens[rng() % 10]);
          break;
      }
    }
    auto a = embert::sim::ParseNpy(s);
    if (!a.ok()) continue;
    int64_t n = 1;
    for (int64_t d : a->shape) n *= d;
    if (static_cast<int64_t>(a->values.size()) != n) {
      std::fprintf(stderr, "inconsistent array at iteration %d\n", iter);
      ++bad;
    }
    ++ok;
  }
  std::printf("npy_fuzz: %d accepted, %d inconsistent\n", ok, bad);
  return bad == 0 && ok > 0 ? 0 : 1;
}
