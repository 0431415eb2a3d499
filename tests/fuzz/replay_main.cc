// The driver of a fuzz target in a build without libFuzzer (gcc, CI's main
// build): runs every file of the corpus folders given, then a fixed number of
// deterministic mutations of them (byte flips, truncations, splices, odd
// numbers), and says how many ran. A finding aborts, as under libFuzzer.
//   TARGET [--mutations N] [--seed S] CORPUS_DIR|FILE...
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "fuzz_target.h"

extern "C" __attribute__((weak)) int LLVMFuzzerInitialize(int* argc, char*** argv);

namespace {

constexpr size_t kMaxMutatedBytes = 1 << 16;

std::vector<std::string> ReadCorpus(const std::vector<std::string>& paths) {
  std::vector<std::filesystem::path> files;
  for (const std::string& p : paths) {
    if (std::filesystem::is_directory(p)) {
      for (const auto& e : std::filesystem::directory_iterator(p)) {
        if (e.is_regular_file()) files.push_back(e.path());
      }
    } else {
      files.emplace_back(p);
    }
  }
  std::sort(files.begin(), files.end());  // the same order everywhere
  std::vector<std::string> corpus;
  for (const auto& f : files) {
    std::ifstream in(f, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    corpus.push_back(ss.str());
  }
  return corpus;
}

void InsertOddValue(std::string* s, std::mt19937_64& rng) {
  static const std::string kOdd[] = {std::string("\xff\xff\xff\xff\xff\xff\xff\xff\xff\x01", 10),
                                     std::string("\xff\xff\xff\x7f", 4),
                                     std::string("\x00\x00\x80\x7f", 4),  // +inf as a float
                                     std::string("\x00\x00\xc0\x7f", 4),  // NaN
                                     std::string(8, '\0'),
                                     "18446744073709551616",
                                     "-1",
                                     "1e308",
                                     "NaN",
                                     "null",
                                     "[]",
                                     "{}"};
  const std::string& v = kOdd[rng() % std::size(kOdd)];
  const size_t at = s->empty() ? 0 : rng() % s->size();
  if (rng() % 2 == 0 || s->size() - at < v.size()) {
    s->insert(at, v);
  } else {
    s->replace(at, v.size(), v);
  }
}

std::string Mutate(const std::vector<std::string>& corpus, std::mt19937_64& rng) {
  std::string s = corpus[rng() % corpus.size()];
  const int edits = 1 + static_cast<int>(rng() % 4);
  for (int e = 0; e < edits; ++e) {
    const size_t at = s.empty() ? 0 : rng() % s.size();
    switch (rng() % 6) {
      case 0:  // flip a bit
        if (!s.empty()) s[at] = static_cast<char>(s[at] ^ (1 << (rng() % 8)));
        break;
      case 1:  // truncate
        s.resize(at);
        break;
      case 2: {  // splice in a piece of another input
        const std::string& o = corpus[rng() % corpus.size()];
        if (o.empty()) break;
        const size_t from = rng() % o.size();
        s.insert(at, o.substr(from, rng() % (o.size() - from + 1)));
        break;
      }
      case 3:
        InsertOddValue(&s, rng);
        break;
      case 4:  // overwrite a byte
        if (!s.empty()) s[at] = static_cast<char>(rng());
        break;
      default:  // duplicate a range (repeated fields and records grow)
        if (!s.empty()) s.insert(at, s.substr(at, rng() % (s.size() - at + 1)));
        break;
    }
  }
  if (s.size() > kMaxMutatedBytes) s.resize(kMaxMutatedBytes);
  return s;
}

void Run(const std::string& input) {
  LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(input.data()), input.size());
}

}  // namespace

int main(int argc, char** argv) {
  if (LLVMFuzzerInitialize != nullptr) LLVMFuzzerInitialize(&argc, &argv);
  long mutations = 2000;
  uint64_t seed = 1;
  std::vector<std::string> paths;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--mutations") == 0 && i + 1 < argc) {
      mutations = std::strtol(argv[++i], nullptr, 10);
    } else if (std::strcmp(argv[i], "--seed") == 0 && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else {
      paths.emplace_back(argv[i]);
    }
  }
  const std::vector<std::string> corpus = ReadCorpus(paths);
  if (corpus.empty()) {
    std::fprintf(stderr, "usage: %s [--mutations N] [--seed S] CORPUS_DIR|FILE... (no corpus file found)\n",
                 argv[0]);
    return 2;
  }
  for (const std::string& input : corpus) Run(input);
  std::mt19937_64 rng(seed);
  for (long i = 0; i < mutations; ++i) Run(Mutate(corpus, rng));
  std::printf("%s: %zu seeds and %ld mutations ran, no finding\n",
              std::filesystem::path(argv[0]).filename().c_str(), corpus.size(), mutations);
  return 0;
}
