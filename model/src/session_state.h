// What a session holds between steps (the definition behind Session::State).
#ifndef EMBERT_MODEL_SRC_SESSION_STATE_H_
#define EMBERT_MODEL_SRC_SESSION_STATE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "embert/model/model.h"
#include "embert/model/tokenizer.h"

namespace embert::model {

struct Session::State {
  uint64_t config_fingerprint = 0;        // refuses use with another model's config
  std::vector<std::string> instructions;  // the step instructions plus "stop."
  std::vector<EncodedPair> tokens;        // [CLS] goal [SEP] instruction [SEP], per instruction
  int instruction = 0;                    // instruction the next step uses
  int step = 0;
  int prev_action = 0;  // index into the action table; num_actions = START

  // language cache: the layer inputs of text rows 1..L-1 for every encoder
  // layer (keys/values are recomputed from them, which halves the cache) and
  // the final state of the last [SEP] row
  int cache_instruction = -1;
  int text_rows = 0;               // L - 1
  std::vector<float> text_inputs;  // [layers, text_rows, hidden]
  std::vector<float> sep_state;    // [hidden]

  // decoder memory as per-layer projected keys/values in a ring of mem_len slots;
  // slot `mem_head` holds the oldest entry and is overwritten by the next step
  int mem_head = 0;
  int mem_filled = 0;         // slots that hold a state (the rest are the initial zeros)
  std::vector<float> mem_kv;  // [decoder_layers, 2 (k, v), mem_len, heads * head_dim]
};

// FNV-1a of the config's JSON form.
uint64_t ConfigFingerprint(const ModelConfig& config);

}  // namespace embert::model

#endif  // EMBERT_MODEL_SRC_SESSION_STATE_H_
