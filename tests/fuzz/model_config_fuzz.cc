// Fuzz target for config.json (model/config.h) and the model loader that
// reads it: an accepted config round-trips through its JSON form, and is then
// loaded beside the tiny fuzz model's weights and vocabulary (Model::Load
// must refuse a config that does not fit them), and a model that loads takes
// a session and a step.
#include <filesystem>

#include "embert/model/config.h"
#include "embert/model/model.h"
#include "fuzz_target.h"
#include "model_probe.h"

namespace {

std::string* folder = nullptr;  // config.json here, the weights and vocabulary linked

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const std::string model = embert::fuzz::FuzzModelDir();
  folder = new std::string(embert::fuzz::ScratchDir("model_config"));
  for (const char* f : {"model.safetensors", "vocab.txt"}) {
    std::filesystem::create_symlink(std::filesystem::absolute(model + "/" + f), *folder + "/" + f);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto c = embert::model::ParseModelConfig(text);
  if (!c.ok()) return 0;
  const std::string json = embert::model::ModelConfigToJson(*c);
  auto again = embert::model::ParseModelConfig(json);
  FUZZ_CHECK(again.ok(), "an accepted config's JSON is refused: %s", again.status().ToString().c_str());
  FUZZ_CHECK(embert::model::ModelConfigToJson(*again) == json, "the config's JSON does not round-trip");
  FUZZ_CHECK(embert::fuzz::WriteFileBytes(*folder + "/config.json", text), "cannot write config.json");
  auto model = embert::model::Model::Load(*folder);
  if (!model.ok()) return 0;
  auto session = (*model)->NewSession("put the apple in the fridge.", {"walk to the fridge."});
  if (session.ok()) (void)embert::fuzz::ProbeStep(**model, *session);
  return 0;
}
