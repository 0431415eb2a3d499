// Whether an instruction names an object's class.
//
// The model tags each detection with its likeliest class (StepOutput.
// object_tags); the model folder names the classes and, per interaction, the
// classes it targeted in the training data (config.json object_tag_classes,
// object_tag_targets). A class is named by a text when one of the words of its
// name ("AlarmClock": "alarm", "clock"), or one of the few other words ALFRED's
// annotators use for it ("refrigerator" for Fridge, "countertop" for
// CounterTop), is one of the text's words. the object
// grounding rule (docs/api.md, "Policies") uses it to keep an interaction on an object
// the goal or the present instruction names.
#ifndef EMBERT_POLICY_CLASS_WORDS_H_
#define EMBERT_POLICY_CLASS_WORDS_H_

#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"

namespace embert::policy {

class ClassWords {
 public:
  using WordSet = absl::flat_hash_set<std::string>;

  // `classes` in tag order ("" for an unnamed class); `targets`, per action
  // name, some of them.
  ClassWords(const std::vector<std::string>& classes,
             const std::map<std::string, std::vector<std::string>>& targets);

  // Whether `action` has target classes: without, there is nothing to ground it in.
  bool has_targets(const std::string& action) const { return targets_.contains(action); }

  // The words of a class name, lower-cased: "AlarmClock" -> {"alarm", "clock"},
  // "TVStand" -> {"tv", "stand"}, "CD" -> {"cd"}.
  static std::vector<std::string> NameWords(std::string_view name);

  // Adds the words of `text` (its runs of ASCII letters, lower-cased) to
  // `words`, each also in the singular forms that English plurals drop to
  // ("apples" -> "apple", "potatoes" -> "potato", "knives" -> "knife").
  static void AddTextWords(std::string_view text, WordSet* words);

  // AddTextWords, but for the words of a "from" phrase ("move a book from the
  // bed to the desk": "bed"), up to the word that says where the object goes
  // ("to", "in", "on", "put", ...) or a ',', '.' or ';': where the object
  // comes from is not where it goes.
  static void AddDestinationWords(std::string_view text, WordSet* words);

  // Whether tag class `k` is a target of `action` and one of its name's words is in `words`.
  bool Names(const std::string& action, int k, const WordSet& words) const;
  // Whether some target class of `action` other than `except` has a word in `words`.
  bool NamesAny(const std::string& action, const WordSet& words, int except = -1) const;
  // Whether some target class of `action` that `other` does not target has a
  // word in `words` that no class `other` targets has: "desk" names the desk,
  // and so not the desk lamp when `other` targets the desk.
  bool NamesAnyNotTargetOf(const std::string& action, const std::string& other, const WordSet& words) const;

 private:
  std::vector<std::vector<std::string>> words_;                  // per class
  absl::flat_hash_map<std::string, std::vector<bool>> targets_;  // per action, per class
};

}  // namespace embert::policy

#endif  // EMBERT_POLICY_CLASS_WORDS_H_
