// Whether an instruction names an object's class.
//
// The model tags each detection with its likeliest class (StepOutput.
// object_tags); the model folder names the classes and says which of them
// can be picked up (config.json object_tag_classes, object_tag_pickupable).
// A class is named by a text when one of the words of its name ("AlarmClock":
// "alarm", "clock") is one of the text's words. embertd's pickup grounding
// (docs/api.md) uses it to keep a PickupObject on an object the goal or the
// present instruction names.
#ifndef EMBERT_SERVER_CLASS_WORDS_H_
#define EMBERT_SERVER_CLASS_WORDS_H_

#include <string>
#include <string_view>
#include <vector>

#include "absl/container/flat_hash_set.h"

namespace embert::server {

class ClassWords {
 public:
  using WordSet = absl::flat_hash_set<std::string>;

  // `classes` in tag order ("" for an unnamed class); `pickupable`, a subset.
  ClassWords(const std::vector<std::string>& classes, const std::vector<std::string>& pickupable);

  // False when the model names no pickupable class: there is nothing to ground.
  bool has_pickupable() const { return has_pickupable_; }

  // The words of a class name, lower-cased: "AlarmClock" -> {"alarm", "clock"},
  // "TVStand" -> {"tv", "stand"}, "CD" -> {"cd"}.
  static std::vector<std::string> NameWords(std::string_view name);

  // Adds the words of `text` (its runs of ASCII letters, lower-cased) to
  // `words`, each also in the singular forms that English plurals drop to
  // ("apples" -> "apple", "potatoes" -> "potato", "knives" -> "knife").
  static void AddTextWords(std::string_view text, WordSet* words);

  // Whether tag class `k` can be picked up and one of its name's words is in `words`.
  bool NamesPickupable(int k, const WordSet& words) const;
  // Whether some class that can be picked up has a word in `words`.
  bool NamesAnyPickupable(const WordSet& words) const;

 private:
  std::vector<std::vector<std::string>> words_;  // per class
  std::vector<bool> pickupable_;
  bool has_pickupable_ = false;
};

}  // namespace embert::server

#endif  // EMBERT_SERVER_CLASS_WORDS_H_
