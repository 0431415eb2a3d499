#include "embert/model/config.h"

#include <algorithm>
#include <fstream>
#include <sstream>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "nlohmann/json.hpp"

namespace embert::model {
namespace {

using nlohmann::json;

// reads one integer key into *out, checking [lo, hi]
absl::Status ReadInt(const json& j, const char* key, int lo, int hi, int* out) {
  auto it = j.find(key);
  if (it == j.end()) return absl::OkStatus();  // keep the default
  if (!it->is_number_integer()) {
    return absl::InvalidArgumentError(absl::StrCat("config.json: key '", key, "' must be an integer"));
  }
  const auto v = it->get<long long>();
  if (v < lo || v > hi) {
    return absl::InvalidArgumentError(
        absl::StrCat("config.json: key '", key, "' is ", v, ", must be in [", lo, ", ", hi, "]"));
  }
  *out = static_cast<int>(v);
  return absl::OkStatus();
}

absl::Status ReadFloat(const json& j, const char* key, float lo, float hi, float* out) {
  auto it = j.find(key);
  if (it == j.end()) return absl::OkStatus();
  if (!it->is_number()) {
    return absl::InvalidArgumentError(absl::StrCat("config.json: key '", key, "' must be a number"));
  }
  const double v = it->get<double>();
  if (!(v >= lo && v <= hi)) {
    return absl::InvalidArgumentError(
        absl::StrCat("config.json: key '", key, "' is ", v, ", must be in [", lo, ", ", hi, "]"));
  }
  *out = static_cast<float>(v);
  return absl::OkStatus();
}

#define EMBERT_RETURN_IF_ERROR(expr) \
  do {                               \
    absl::Status _st = (expr);       \
    if (!_st.ok()) return _st;       \
  } while (0)

// the scalar keys of config.json, each once: parsing, the known-key check
// and ModelConfigToJson all read these tables
struct IntKey {
  const char* key;
  int ModelConfig::*member;
  int lo, hi;
};
struct FloatKey {
  const char* key;
  float ModelConfig::*member;
  float lo, hi;
};
struct BoolKey {
  const char* key;
  bool ModelConfig::*member;
};

constexpr IntKey kIntKeys[] = {
    {"vocab_size", &ModelConfig::vocab_size, 5, 1 << 20},
    {"hidden_size", &ModelConfig::hidden_size, 1, 8192},
    {"num_hidden_layers", &ModelConfig::num_hidden_layers, 1, 128},
    {"num_attention_heads", &ModelConfig::num_attention_heads, 1, 128},
    {"intermediate_size", &ModelConfig::intermediate_size, 1, 65536},
    {"max_position_embeddings", &ModelConfig::max_position_embeddings, 8, 8192},
    {"type_vocab_size", &ModelConfig::type_vocab_size, 2, 16},
    {"visual_feature_dim", &ModelConfig::visual_feature_dim, 1, 65536},
    {"img_projection_dim", &ModelConfig::img_projection_dim, 1, 65536},
    {"image_width", &ModelConfig::image_width, 1, 8192},
    {"image_height", &ModelConfig::image_height, 1, 8192},
    {"decoder_layers", &ModelConfig::decoder_layers, 1, 64},
    {"decoder_heads", &ModelConfig::decoder_heads, 1, 128},
    {"decoder_head_dim", &ModelConfig::decoder_head_dim, 1, 1024},
    {"decoder_inner_size", &ModelConfig::decoder_inner_size, 1, 65536},
    {"decoder_mem_len", &ModelConfig::decoder_mem_len, 1, 4096},
    {"action_embedding_dim", &ModelConfig::action_embedding_dim, 1, 8192},
    {"num_object_classes", &ModelConfig::num_object_classes, 0, 100000},
    {"object_tags", &ModelConfig::object_tags, 0, 4096},
    {"max_text_length", &ModelConfig::max_text_length, 8, 8192},
};
constexpr FloatKey kFloatKeys[] = {
    {"layer_norm_eps", &ModelConfig::layer_norm_eps, 1e-20f, 1e-1f},
    {"decoder_layer_norm_eps", &ModelConfig::decoder_layer_norm_eps, 1e-20f, 1e-1f},
    {"next_instruction_threshold", &ModelConfig::next_instruction_threshold, 0.0f, 1.0f},
};
constexpr BoolKey kBoolKeys[] = {
    {"has_receptacle_scorer", &ModelConfig::has_receptacle_scorer},
    {"decoder_mask_empty_memory", &ModelConfig::decoder_mask_empty_memory},
    {"actor_reads_target", &ModelConfig::actor_reads_target},
};
// keys with a shape of their own, read one by one in ParseModelConfig
constexpr const char* kOtherKeys[] = {
    "objects_per_view", "actions", "object_tag_classes", "object_tag_targets", "object_heading",
    "model_type",       "note",
};

bool IsKnownKey(const std::string& key) {
  for (const IntKey& k : kIntKeys) {
    if (key == k.key) return true;
  }
  for (const FloatKey& k : kFloatKeys) {
    if (key == k.key) return true;
  }
  for (const BoolKey& k : kBoolKeys) {
    if (key == k.key) return true;
  }
  for (const char* k : kOtherKeys) {
    if (key == k) return true;
  }
  return false;
}

absl::Status ReadScalars(const json& j, ModelConfig* c) {
  for (const IntKey& k : kIntKeys) EMBERT_RETURN_IF_ERROR(ReadInt(j, k.key, k.lo, k.hi, &(c->*k.member)));
  for (const FloatKey& k : kFloatKeys) {
    EMBERT_RETURN_IF_ERROR(ReadFloat(j, k.key, k.lo, k.hi, &(c->*k.member)));
  }
  for (const BoolKey& k : kBoolKeys) {
    if (auto it = j.find(k.key); it != j.end()) {
      if (!it->is_boolean()) {
        return absl::InvalidArgumentError(absl::StrCat("config.json: key '", k.key, "' must be a boolean"));
      }
      c->*k.member = it->get<bool>();
    }
  }
  return absl::OkStatus();
}

// an array of names of at most 64 bytes; `what` names it in errors
absl::Status ReadNames(const json& a, const std::string& what, std::vector<std::string>* out) {
  if (!a.is_array()) {
    return absl::InvalidArgumentError(absl::StrCat("config.json: ", what, " must be an array of strings"));
  }
  for (const json& n : a) {
    if (!n.is_string() || n.get<std::string>().size() > 64) {
      return absl::InvalidArgumentError(
          absl::StrCat("config.json: ", what, " must hold strings of at most 64 bytes"));
    }
    out->push_back(n.get<std::string>());
  }
  return absl::OkStatus();
}

// the keys of kOtherKeys, each with its own shape
absl::Status ReadShapedKeys(const json& j, ModelConfig* c) {
  if (auto it = j.find("objects_per_view"); it != j.end()) {
    if (!it->is_array() || it->size() != 4) {
      return absl::InvalidArgumentError("config.json: key 'objects_per_view' must be an array of 4 integers");
    }
    for (int v = 0; v < 4; ++v) {
      const json& n = (*it)[v];
      if (!n.is_number_integer() || n.get<long long>() < 1 || n.get<long long>() > 1024) {
        return absl::InvalidArgumentError(
            absl::StrCat("config.json: key 'objects_per_view[", v, "]' must be an integer in [1, 1024]"));
      }
      c->objects_per_view[v] = n.get<int>();
    }
  }
  if (auto it = j.find("actions"); it != j.end()) {
    if (!it->is_array() || it->size() < 2) {
      return absl::InvalidArgumentError("config.json: key 'actions' must be an array of at least 2 names");
    }
    c->actions.clear();
    for (const json& n : *it) {
      if (!n.is_string() || n.get<std::string>().empty()) {
        return absl::InvalidArgumentError("config.json: key 'actions' must hold non-empty strings");
      }
      c->actions.push_back(n.get<std::string>());
    }
  }
  if (auto it = j.find("object_tag_classes"); it != j.end()) {
    EMBERT_RETURN_IF_ERROR(ReadNames(*it, "key 'object_tag_classes'", &c->object_tag_classes));
  }
  if (auto it = j.find("object_tag_targets"); it != j.end()) {
    if (!it->is_object()) {
      return absl::InvalidArgumentError(
          "config.json: key 'object_tag_targets' must be an object from action names to arrays of class "
          "names");
    }
    for (const auto& [action, names] : it->items()) {
      EMBERT_RETURN_IF_ERROR(ReadNames(names, absl::StrCat("'object_tag_targets.", action, "'"),
                                       &c->object_tag_targets[action]));
    }
  }
  if (auto it = j.find("object_heading"); it != j.end()) {
    const std::string v = it->is_string() ? it->get<std::string>() : std::string();
    if (v == "world") {
      c->object_heading = ObjectHeading::kWorld;
    } else if (v == "agent") {
      c->object_heading = ObjectHeading::kAgent;
    } else {
      return absl::InvalidArgumentError(absl::StrCat("config.json: key 'object_heading' is ", it->dump(),
                                                     ", must be \"world\" or \"agent\""));
    }
  }

  return absl::OkStatus();
}

// rules between keys, once every key is read
absl::Status CheckCrossFields(const ModelConfig& c) {
  if (c.hidden_size % c.num_attention_heads != 0) {
    return absl::InvalidArgumentError(absl::StrCat("config.json: 'hidden_size' (", c.hidden_size,
                                                   ") must be divisible by 'num_attention_heads' (",
                                                   c.num_attention_heads, ")"));
  }
  if (!c.object_tag_classes.empty() && static_cast<int>(c.object_tag_classes.size()) != c.object_tags) {
    return absl::InvalidArgumentError(absl::StrCat("config.json: 'object_tag_classes' has ",
                                                   c.object_tag_classes.size(), " names, 'object_tags' is ",
                                                   c.object_tags));
  }
  for (const auto& [action, names] : c.object_tag_targets) {
    if (c.ActionIndex(action) < 0) {
      return absl::InvalidArgumentError(absl::StrCat("config.json: 'object_tag_targets' has '", action,
                                                     "', which is not one of 'actions'"));
    }
    for (const std::string& name : names) {
      if (name.empty() || std::find(c.object_tag_classes.begin(), c.object_tag_classes.end(), name) ==
                              c.object_tag_classes.end()) {
        return absl::InvalidArgumentError(absl::StrCat("config.json: 'object_tag_targets.", action,
                                                       "' names '", name,
                                                       "', which is not one of 'object_tag_classes'"));
      }
    }
  }
  if (c.max_text_length > c.max_position_embeddings) {
    return absl::InvalidArgumentError(absl::StrCat("config.json: 'max_text_length' (", c.max_text_length,
                                                   ") must not exceed 'max_position_embeddings' (",
                                                   c.max_position_embeddings, ")"));
  }
  return absl::OkStatus();
}

}  // namespace

int ModelConfig::ActionIndex(std::string_view name) const {
  const auto it = std::find(actions.begin(), actions.end(), name);
  return it == actions.end() ? -1 : static_cast<int>(it - actions.begin());
}

ActionKind ActionKinds::KindOf(std::string_view name) {
  if (name == "Stop") return ActionKind::kStop;
  if (IsMoveName(name) || name == "LookUp" || name == "LookDown") return ActionKind::kNavigation;
  return ActionKind::kInteraction;
}

bool ActionKinds::IsMoveName(std::string_view name) {
  return name == "MoveAhead" || name == "RotateLeft" || name == "RotateRight";
}

ActionKinds::ActionKinds(const ModelConfig& config) {
  for (const std::string& a : config.actions) {
    kinds_.push_back(KindOf(a));
    move_.push_back(IsMoveName(a) ? 1 : 0);
  }
}

std::vector<std::string> ModelConfig::AlfredActions() {
  return {"MoveAhead",       "RotateLeft",  "RotateRight", "LookUp",      "LookDown",
          "PickupObject",    "PutObject",   "OpenObject",  "CloseObject", "ToggleObjectOn",
          "ToggleObjectOff", "SliceObject", "Stop"};
}

absl::StatusOr<ModelConfig> ParseModelConfig(std::string_view json_text) {
  json j = json::parse(json_text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return absl::InvalidArgumentError("config.json: not valid JSON");
  if (!j.is_object()) return absl::InvalidArgumentError("config.json: top level must be an object");
  for (const auto& [key, value] : j.items()) {
    if (!IsKnownKey(key))
      return absl::InvalidArgumentError(absl::StrCat("config.json: unknown key '", key, "'"));
  }

  ModelConfig c;
  c.actions = ModelConfig::AlfredActions();
  EMBERT_RETURN_IF_ERROR(ReadScalars(j, &c));

  EMBERT_RETURN_IF_ERROR(ReadShapedKeys(j, &c));
  EMBERT_RETURN_IF_ERROR(CheckCrossFields(c));
  return c;
}

absl::StatusOr<ModelConfig> LoadModelConfig(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open ", path));
  std::ostringstream text;
  text << in.rdbuf();
  auto config = ParseModelConfig(text.str());
  if (!config.ok()) {
    return absl::Status(config.status().code(), absl::StrCat(path, ": ", config.status().message()));
  }
  return config;
}

std::string ModelConfigToJson(const ModelConfig& c) {
  json j = {
      {"model_type", "embert"},
      {"objects_per_view", c.objects_per_view},
      {"object_heading", c.object_heading == ObjectHeading::kAgent ? "agent" : "world"},
      {"actions", c.actions},
      {"object_tag_classes", c.object_tag_classes},
      {"object_tag_targets", c.object_tag_targets},
  };
  for (const IntKey& k : kIntKeys) j[k.key] = c.*k.member;
  for (const FloatKey& k : kFloatKeys) j[k.key] = c.*k.member;
  for (const BoolKey& k : kBoolKeys) j[k.key] = c.*k.member;
  return j.dump(2) + "\n";
}

}  // namespace embert::model
