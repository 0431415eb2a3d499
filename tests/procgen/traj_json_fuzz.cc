// Fuzz target for the procedural traj_data.json reader: a seed corpus of
// generated files plus deterministic mutations (byte flips, truncations,
// splices, huge numbers). FromTrajJson must answer with a value or an error,
// never crash; what it accepts must build a World and replay without crashing.
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "embert/sim/procgen/generate.h"
#include "embert/sim/replay.h"

namespace {

using embert::sim::procgen::FromTrajJson;

uint64_t Next(uint64_t* s) {
  *s = *s * 6364136223846793005ull + 1442695040888963407ull;
  return *s >> 17;
}

std::string Mutate(const std::vector<std::string>& corpus, uint64_t* s) {
  std::string m = corpus[Next(s) % corpus.size()];
  const int edits = 1 + static_cast<int>(Next(s) % 4);
  for (int e = 0; e < edits && !m.empty(); ++e) {
    const size_t at = Next(s) % m.size();
    switch (Next(s) % 6) {
      case 0:
        m[at] = static_cast<char>(Next(s));
        break;
      case 1:
        m.resize(at);
        break;
      case 2: {
        const std::string& other = corpus[Next(s) % corpus.size()];
        const size_t from = Next(s) % other.size();
        m = m.substr(0, at) + other.substr(from, Next(s) % 400);
        break;
      }
      case 3: {
        // a number somewhere becomes huge, negative or fractional
        static const char* kNums[] = {"1e308", "-99999999999", "18446744073709551616",
                                      "0.5",   "-1",           "2147483648"};
        const size_t d = m.find_first_of("0123456789", at);
        if (d != std::string::npos) m.replace(d, 1, kNums[Next(s) % 6]);
        break;
      }
      case 4:
        m.erase(at, Next(s) % 64);
        break;
      default: {
        static const char* kTokens[] = {"null", "[]", "{}", "\"\"", "true", "\"Apple\"", "\"PutObject\""};
        m.insert(at, kTokens[Next(s) % 7]);
        break;
      }
    }
  }
  return m;
}

}  // namespace

int main() {
  std::vector<std::string> corpus;
  for (int i = 0; i < 7; ++i) {
    auto t = embert::sim::procgen::GenerateTask(embert::sim::procgen::Split::kTrain, 31, i);
    if (!t.ok()) {
      std::fprintf(stderr, "seed corpus: %s\n", std::string(t.status().message()).c_str());
      return 1;
    }
    corpus.push_back(embert::sim::procgen::ToTrajJson(*t));
  }
  corpus.push_back("{}");
  corpus.push_back("[1, 2, {\"task_type\": 3}]");
  uint64_t s = 0x5eed;
  int accepted = 0, rejected = 0, replayed = 0;
  for (int i = 0; i < 3000; ++i) {
    const std::string input =
        i < static_cast<int>(corpus.size()) ? corpus[static_cast<size_t>(i)] : Mutate(corpus, &s);
    auto t = FromTrajJson(input);
    if (!t.ok()) {
      ++rejected;
      continue;
    }
    ++accepted;
    // accepted files go all the way through the core's replay (a few, to stay fast)
    if (replayed < 200) {
      embert::sim::ReplayExpert(embert::sim::procgen::ToReplayEpisode(*t));
      ++replayed;
    }
  }
  std::printf("traj_json_fuzz: %d accepted, %d rejected, %d replayed\n", accepted, rejected, replayed);
  return accepted >= 7 && rejected > 0 ? 0 : 1;
}
