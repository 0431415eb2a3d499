// Fuzz target for the safetensors header parser and config.json: feeds a seed
// corpus plus deterministic mutations (byte flips, truncations, splices, huge
// numbers) and must not crash. g++ has no libFuzzer, so this runs standalone.
//   embert_model_fuzz safetensors|config [iterations] [seed]
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "embert/model/config.h"
#include "embert/model/safetensors.h"

namespace embert::model {
namespace {

std::vector<std::string> SafetensorsSeeds() {
  std::vector<std::string> seeds;
  SafetensorsWriter w;
  const std::vector<float> v = {1, 2, 3, 4, 5, 6};
  w.Add("embert.bert.embeddings.LayerNorm.weight", {2, 3}, v);
  w.AddRaw("half", DType::kF16, {2}, std::string(4, '\x3c'));
  w.AddRaw("bf", DType::kBF16, {1, 2}, std::string(4, '\x3f'));
  w.SetMetadata("format", "pt");
  seeds.push_back(w.Serialize());
  SafetensorsWriter empty;
  seeds.push_back(empty.Serialize());
  return seeds;
}

std::vector<std::string> ConfigSeeds() {
  ModelConfig c;
  c.actions = ModelConfig::AlfredActions();
  std::vector<std::string> seeds = {ModelConfigToJson(c), "{}"};
  c.hidden_size = 64;
  c.num_attention_heads = 4;
  c.objects_per_view = {8, 4, 4, 4};
  seeds.push_back(ModelConfigToJson(c));
  return seeds;
}

std::string Mutate(const std::vector<std::string>& corpus, std::mt19937_64& rng) {
  std::string s = corpus[rng() % corpus.size()];
  const int edits = 1 + static_cast<int>(rng() % 4);
  static const char* kHuge[] = {"18446744073709551615", "9223372036854775807", "-1", "1e308", "4294967296",
                                "0", "NaN", "[]", "{}", "\"\"", "null", "\xff\xfe"};
  for (int e = 0; e < edits; ++e) {
    const size_t at = s.empty() ? 0 : rng() % s.size();
    switch (rng() % 6) {
      case 0:  // flip a byte
        if (!s.empty()) s[at] = static_cast<char>(s[at] ^ (1 << (rng() % 8)));
        break;
      case 1:  // truncate
        s.resize(at);
        break;
      case 2: {  // splice with another seed
        const std::string& o = corpus[rng() % corpus.size()];
        const size_t from = o.empty() ? 0 : rng() % o.size();
        s = s.substr(0, at) + o.substr(from);
        break;
      }
      case 3: {  // replace a run of digits with a huge or odd number
        size_t d = s.find_first_of("0123456789", at);
        if (d == std::string::npos) break;
        size_t end = s.find_first_not_of("0123456789", d);
        s.replace(d, (end == std::string::npos ? s.size() : end) - d, kHuge[rng() % 12]);
        break;
      }
      case 4:  // overwrite the size field
        if (s.size() >= 8) {
          const uint64_t n = rng() % 3 == 0 ? rng() : rng() % (s.size() + 16);
          std::memcpy(s.data(), &n, 8);
        }
        break;
      default:  // insert random bytes
        for (int k = 0; k < 8; ++k) s.insert(s.begin() + static_cast<long>(std::min(at, s.size())), static_cast<char>(rng()));
    }
  }
  return s;
}

int Run(bool safetensors, int iterations, uint64_t seed) {
  const std::vector<std::string> corpus = safetensors ? SafetensorsSeeds() : ConfigSeeds();
  std::mt19937_64 rng(seed);
  int accepted = 0;
  for (int i = 0; i < iterations; ++i) {
    const std::string input = i < static_cast<int>(corpus.size()) ? corpus[i] : Mutate(corpus, rng);
    if (safetensors) {
      auto f = SafetensorsFile::FromBytes(input);
      if (f.ok()) {
        ++accepted;
        // every accepted tensor can be read in full
        for (const TensorInfo& t : (*f)->tensors()) {
          std::vector<float> out(static_cast<size_t>(t.numel()));
          SafetensorsFile::ToFloat(t, out);
        }
      }
    } else {
      auto c = ParseModelConfig(input);
      if (c.ok()) {
        ++accepted;
        // an accepted config round-trips
        if (!ParseModelConfig(ModelConfigToJson(*c)).ok()) {
          std::fprintf(stderr, "config accepted but its JSON form is refused\n");
          return 1;
        }
      }
    }
  }
  std::printf("[fuzz %s] %d inputs, %d accepted, no crash\n", safetensors ? "safetensors" : "config", iterations,
              accepted);
  return accepted >= static_cast<int>(corpus.size()) ? 0 : 1;
}

}  // namespace
}  // namespace embert::model

int main(int argc, char** argv) {
  if (argc < 2 || (std::strcmp(argv[1], "safetensors") != 0 && std::strcmp(argv[1], "config") != 0)) {
    std::fprintf(stderr, "usage: %s safetensors|config [iterations] [seed]\n", argv[0]);
    return 2;
  }
  const int iterations = argc > 2 ? std::atoi(argv[2]) : 5000;
  const uint64_t seed = argc > 3 ? std::strtoull(argv[3], nullptr, 10) : 1;
  return embert::model::Run(std::strcmp(argv[1], "safetensors") == 0, iterations, seed);
}
