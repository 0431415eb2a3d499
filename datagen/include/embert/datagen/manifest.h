// manifest.json of a shard folder (docs/training.md): the run's parameters
// and the finished shards, so that a run resumes where an earlier one of the
// same parameters stopped and refuses a folder another run wrote.
#ifndef EMBERT_DATAGEN_MANIFEST_H_
#define EMBERT_DATAGEN_MANIFEST_H_

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"

namespace embert::datagen {

// What a run selected and how it made its trajectories.
struct ManifestParams {
  std::string split;
  bool generated_source = false;   // procedural tasks, not ALFRED's
  std::vector<std::string> tasks;  // named tasks (datagen --task) instead of the split's
  int shard_size = 32;
  int selected = 0;  // trajectories selected
  int stride = 1, limit = 0, generated = 0;
  bool leaves_out_dev = false;  // a train run without dev's trajectories: selection.left_out "dev"
  uint64_t seed = 0;            // of the generated tasks (0 for ALFRED)
  // DAgger rollouts: {"model", "beta", "seed", "preset"}; null for the expert's replay
  nlohmann::json policy;
};

class Manifest {
 public:
  explicit Manifest(const ManifestParams& p);

  // Takes over the finished shards of the manifest at `path` when it was
  // written with the same parameters; FailedPrecondition naming the first
  // field that differs, or a file that is not a JSON object.
  absl::Status Resume(const std::filesystem::path& path);

  // shard k is listed and its file is in `dir`
  bool Done(int k, const std::filesystem::path& dir) const;

  // shard k is finished: its entry and the trajectories it dropped
  void Finish(int k, nlohmann::json entry, std::vector<nlohmann::json> dropped);

  // the manifest's text: parameters, "shards" and "dropped" in shard order
  std::string Text() const;

 private:
  nlohmann::json j_;
  std::map<int, nlohmann::json> shards_;
  std::map<int, std::vector<nlohmann::json>> dropped_;
};

}  // namespace embert::datagen

#endif  // EMBERT_DATAGEN_MANIFEST_H_
