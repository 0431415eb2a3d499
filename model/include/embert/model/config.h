// Model configuration: every size of the EmBERT model, read from a model
// folder's config.json (DESIGN §3).
#ifndef EMBERT_MODEL_CONFIG_H_
#define EMBERT_MODEL_CONFIG_H_

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace embert::model {

// The frame of an object's heading feature sin h, cos h (DESIGN §3).
// kWorld: h = agent yaw + view yaw offset + in-view angle, as DESIGN §3 and
// the released model define it. Every view faces a different quarter, so the
// panorama holds nearly the same detections whichever way the agent faces, and
// in this frame the model cannot tell its own heading: it cannot learn to turn
// towards what it sees. kAgent drops the agent yaw term (h relative to the
// agent's facing), which the models this project trains use.
enum class ObjectHeading { kWorld, kAgent };

// Sizes of the encoder (BERT/OSCAR), the object embedding, the action decoder
// and the heads. Defaults are the full-size model.
struct ModelConfig {
  // encoder
  int vocab_size = 30522;
  int hidden_size = 768;
  int num_hidden_layers = 12;
  int num_attention_heads = 12;
  int intermediate_size = 3072;
  int max_position_embeddings = 512;
  int type_vocab_size = 2;
  float layer_norm_eps = 1e-12f;

  // object embedding: d_f = visual_feature_dim + 3 (angles) + 5 (box)
  int visual_feature_dim = 2048;
  int img_projection_dim = 1024;
  std::array<int, 4> objects_per_view = {36, 18, 18, 18};
  int image_width = 300;
  int image_height = 300;
  ObjectHeading object_heading = ObjectHeading::kWorld;  // config.json "world" | "agent"

  // segment-level recurrent action decoder
  int decoder_layers = 2;
  int decoder_heads = 8;
  int decoder_head_dim = 64;
  int decoder_inner_size = 512;
  int decoder_mem_len = 200;
  int action_embedding_dim = 100;
  float decoder_layer_norm_eps = 1e-5f;
  // true: the memory's empty slots (the zero states before a session's first
  // decoder_mem_len steps) are masked; false: attended to, as released (DESIGN §3)
  bool decoder_mask_empty_memory = false;

  // heads
  std::vector<std::string> actions;  // num_actions names; the last is "Stop"
  int num_object_classes = 0;        // visual region classification; 0 = absent
  bool has_receptacle_scorer = true;
  // true: the action logits also read the object scorer's choice, actor(dec) +
  // target_actor(sum_i softmax(object logits)_i * H_obj_i) over the real detections
  // (docs/model.md); false: actor(dec) only, as released (DESIGN §3)
  bool actor_reads_target = false;
  // > 0: object tags. Each detection's embedding also gets
  // tag_embedding(softmax(tag_classifier(features))), a distribution over this
  // many classes from a fixed classifier fitted to the training detections
  // (train/embert/tags.py, docs/model.md); 0: none, as released (DESIGN §3)
  int object_tags = 0;
  // The tag classes' names in tag order (object_tags of them; "" for an
  // unnamed class), and per interaction action the classes it targeted in the
  // training data ("PickupObject" -> {"Apple", ...}); both empty when
  // unknown. Not used by the network: embertd's object grounding reads them
  // (docs/api.md).
  std::vector<std::string> object_tag_classes;
  std::map<std::string, std::vector<std::string>> object_tag_targets;
  float next_instruction_threshold = 0.75f;

  // text
  int max_text_length = 128;  // [CLS] goal [SEP] instruction [SEP], in tokens

  int num_actions() const { return static_cast<int>(actions.size()); }
  int total_objects() const {
    return objects_per_view[0] + objects_per_view[1] + objects_per_view[2] + objects_per_view[3];
  }
  int object_feature_dim() const { return visual_feature_dim + 3 + 5; }
  // The index of action `name` in `actions`; -1 when there is none.
  int ActionIndex(std::string_view name) const;

  // The 12 ALFRED actions and Stop, in the order the released model uses.
  static std::vector<std::string> AlfredActions();
};

// What an action does, by its name: navigation actions (MoveAhead,
// RotateLeft, RotateRight, LookUp, LookDown) take no object; Stop ends the
// episode; every other action is an interaction on a front-view object.
enum class ActionKind : uint8_t { kNavigation, kInteraction, kStop };

// The kind of each action of a config, computed once. `moves` are the
// navigation actions that change the agent's cell or heading (MoveAhead,
// RotateLeft, RotateRight): the choices of the obstacle rule (DESIGN §3).
class ActionKinds {
 public:
  explicit ActionKinds(const ModelConfig& config);

  static ActionKind KindOf(std::string_view name);
  static bool IsMoveName(std::string_view name);

  int size() const { return static_cast<int>(kinds_.size()); }
  ActionKind kind(int action) const { return kinds_[static_cast<size_t>(action)]; }
  bool navigation(int action) const { return kind(action) == ActionKind::kNavigation; }
  bool interaction(int action) const { return kind(action) == ActionKind::kInteraction; }
  bool stop(int action) const { return kind(action) == ActionKind::kStop; }
  bool move(int action) const { return move_[static_cast<size_t>(action)] != 0; }

 private:
  std::vector<ActionKind> kinds_;
  std::vector<uint8_t> move_;
};

// Parses config.json text. Unknown keys are refused, as are missing required
// keys and out-of-range values; the error names the key and the limit.
absl::StatusOr<ModelConfig> ParseModelConfig(std::string_view json_text);

// Reads and parses `path`.
absl::StatusOr<ModelConfig> LoadModelConfig(const std::string& path);

// Serialises `config` to config.json text that ParseModelConfig accepts.
std::string ModelConfigToJson(const ModelConfig& config);

}  // namespace embert::model

#endif  // EMBERT_MODEL_CONFIG_H_
