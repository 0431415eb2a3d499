// BERT WordPiece tokenizer: BasicTokenizer (clean, CJK split, lower-case,
// accent strip, punctuation split) and greedy longest-match WordPiece over a
// HuggingFace-style vocab.txt (one token per line, id = line number).
#ifndef EMBERT_MODEL_TOKENIZER_H_
#define EMBERT_MODEL_TOKENIZER_H_

#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "absl/status/statusor.h"

namespace embert::model {

// [CLS] goal [SEP] instruction [SEP] with token types 0 for [CLS] goal [SEP]
// and 1 for instruction [SEP].
struct EncodedPair {
  std::vector<int> ids;
  std::vector<int> type_ids;
};

class Tokenizer {
 public:
  // Words longer than this many code points become [UNK], as in BERT.
  static constexpr int kMaxCharsPerWord = 100;

  // The vocabulary must hold [UNK], [CLS] and [SEP]; a repeated token maps to
  // its last line, as in HuggingFace.
  static absl::StatusOr<Tokenizer> FromVocab(std::vector<std::string> tokens);
  static absl::StatusOr<Tokenizer> FromVocabFile(const std::string& path);

  // Basic tokenization only: the words and punctuation marks, lower-cased and
  // accent-stripped. Invalid UTF-8 bytes are dropped.
  static std::vector<std::string> BasicTokenize(std::string_view text);

  // Word pieces of `text` as ids.
  std::vector<int> Encode(std::string_view text) const;
  // Word pieces as strings (for tests and debugging).
  std::vector<std::string> Tokenize(std::string_view text) const;

  // The pair sequence of at most max_len tokens (max_len >= 3). When too long,
  // the longer of goal and instruction loses tokens from its end first, one at
  // a time; both [SEP] markers always stay.
  EncodedPair EncodePair(std::string_view goal, std::string_view instruction, int max_len) const;

  int size() const { return static_cast<int>(tokens_.size()); }
  const std::string& token(int id) const { return tokens_[id]; }
  int unk_id() const { return unk_; }
  int cls_id() const { return cls_; }
  int sep_id() const { return sep_; }

 private:
  void WordPiece(const std::string& word, std::vector<int>* out) const;
  std::vector<std::string> tokens_;
  std::unordered_map<std::string, int> ids_;
  int unk_ = 0, cls_ = 0, sep_ = 0;
};

}  // namespace embert::model

#endif  // EMBERT_MODEL_TOKENIZER_H_
