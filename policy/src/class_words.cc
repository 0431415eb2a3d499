#include "embert/policy/class_words.h"

#include <algorithm>
#include <string_view>
#include <utility>

namespace embert::policy {
namespace {

bool Upper(char c) { return c >= 'A' && c <= 'Z'; }
bool Lower(char c) { return c >= 'a' && c <= 'z'; }
char ToLower(char c) { return Upper(c) ? static_cast<char>(c - 'A' + 'a') : c; }

// Words ALFRED's annotators use for a class that its name's words miss:
// other names ("refrigerator"), and names written as one word ("countertop").
constexpr std::pair<std::string_view, std::string_view> kSynonyms[] = {
    {"AlarmClock", "alarmclock"},
    {"ArmChair", "armchair"},
    {"BasketBall", "basketball"},
    {"Bathtub", "tub"},
    {"BathtubBasin", "tub"},
    {"BathtubBasin", "bathtub"},
    {"Bread", "loaf"},
    {"ButterKnife", "butterknife"},
    {"CD", "disc"},
    {"CD", "disk"},
    {"Cabinet", "cupboard"},
    {"CellPhone", "cellphone"},
    {"Cloth", "rag"},
    {"CoffeeMachine", "coffeemaker"},
    {"CounterTop", "countertop"},
    {"DeskLamp", "light"},
    {"FloorLamp", "light"},
    {"Fridge", "refrigerator"},
    {"GarbageCan", "trash"},
    {"GarbageCan", "bin"},
    {"GarbageCan", "trashcan"},
    {"Glassbottle", "glass"},
    {"Glassbottle", "bottle"},
    {"Kettle", "teapot"},
    {"KeyChain", "keychain"},
    {"Laptop", "computer"},
    {"Pan", "skillet"},
    {"SaltShaker", "saltshaker"},
    {"SideTable", "nightstand"},
    {"Sofa", "couch"},
    {"Statue", "figurine"},
    {"Statue", "sculpture"},
    {"TennisRacket", "racquet"},
    {"Television", "tv"},
};

}  // namespace

ClassWords::ClassWords(const std::vector<std::string>& classes,
                       const std::map<std::string, std::vector<std::string>>& targets) {
  words_.reserve(classes.size());
  for (const std::string& name : classes) {
    words_.push_back(NameWords(name));
    for (const auto& [cls, word] : kSynonyms) {
      if (cls == name) words_.back().emplace_back(word);
    }
  }
  for (const auto& [action, names] : targets) {
    std::vector<bool> is(classes.size(), false);
    bool any = false;
    for (size_t k = 0; k < classes.size(); ++k) {
      is[k] = !classes[k].empty() && std::find(names.begin(), names.end(), classes[k]) != names.end();
      any = any || is[k];
    }
    if (any) targets_[action] = std::move(is);
  }
}

std::vector<std::string> ClassWords::NameWords(std::string_view name) {
  // an upper-case run is one word ("CD") but for its last letter when a
  // lower-case letter follows ("TVStand": "TV", "Stand")
  std::vector<std::string> out;
  size_t i = 0;
  while (i < name.size()) {
    size_t end = i;
    if (Upper(name[i])) {
      while (end < name.size() && Upper(name[end])) ++end;
      if (end < name.size() && Lower(name[end])) {
        if (end - i > 1) {
          --end;  // the run's last capital starts the next word
        } else {
          while (end < name.size() && Lower(name[end])) ++end;
        }
      }
    } else if (Lower(name[i])) {
      while (end < name.size() && Lower(name[end])) ++end;
    } else {
      ++i;  // digits and other characters name nothing
      continue;
    }
    std::string w(name.substr(i, end - i));
    std::transform(w.begin(), w.end(), w.begin(), ToLower);
    out.push_back(std::move(w));
    i = end;
  }
  return out;
}

namespace {

// Calls fn(word, stop) for each run of ASCII letters of `text`, lower-cased;
// `stop` says whether a ',', '.' or ';' came between it and the word before.
template <typename Fn>
void ForEachWord(std::string_view text, Fn fn) {
  size_t i = 0;
  bool stop = false;
  while (i < text.size()) {
    if (!Upper(text[i]) && !Lower(text[i])) {
      stop |= text[i] == ',' || text[i] == '.' || text[i] == ';';
      ++i;
      continue;
    }
    size_t end = i;
    while (end < text.size() && (Upper(text[end]) || Lower(text[end]))) ++end;
    std::string w(text.substr(i, end - i));
    std::transform(w.begin(), w.end(), w.begin(), ToLower);
    i = end;
    fn(std::move(w), stop);
    stop = false;
  }
}

// Adds `w` and the singular forms English plurals drop to.
void AddWord(std::string w, ClassWords::WordSet* words) {
  const size_t n = w.size();
  if (n > 3 && w.ends_with("ies")) words->insert(w.substr(0, n - 3) + "y");
  if (n > 3 && w.ends_with("ves")) words->insert(w.substr(0, n - 3) + "fe");
  if (n > 2 && w.ends_with("es")) words->insert(w.substr(0, n - 2));
  if (n > 1 && w.ends_with('s')) words->insert(w.substr(0, n - 1));
  words->insert(std::move(w));
}

}  // namespace

void ClassWords::AddTextWords(std::string_view text, WordSet* words) {
  ForEachWord(text, [&](std::string w, bool) { AddWord(std::move(w), words); });
}

void ClassWords::AddDestinationWords(std::string_view text, WordSet* words) {
  // the words that end a "from" phrase: where the object goes next, or punctuation
  static const absl::flat_hash_set<std::string_view> kEnds = {"to",  "into", "in",  "on",    "onto", "inside",
                                                              "and", "then", "put", "place", "back", "under"};
  bool from = false;
  ForEachWord(text, [&](std::string w, bool stop) {
    if (stop || kEnds.contains(w)) from = false;
    if (w == "from") {
      from = true;
      return;
    }
    if (!from) AddWord(std::move(w), words);
  });
}

bool ClassWords::Names(const std::string& action, int k, const WordSet& words) const {
  auto it = targets_.find(action);
  if (it == targets_.end() || k < 0 || k >= static_cast<int>(words_.size()) ||
      !it->second[static_cast<size_t>(k)]) {
    return false;
  }
  for (const std::string& w : words_[static_cast<size_t>(k)]) {
    if (words.contains(w)) return true;
  }
  return false;
}

bool ClassWords::NamesAny(const std::string& action, const WordSet& words, int except) const {
  for (int k = 0; k < static_cast<int>(words_.size()); ++k) {
    if (k != except && Names(action, k, words)) return true;
  }
  return false;
}

bool ClassWords::NamesAnyNotTargetOf(const std::string& action, const std::string& other,
                                     const WordSet& words) const {
  auto it = targets_.find(other);
  const auto of_other = [&](int k) { return it != targets_.end() && it->second[static_cast<size_t>(k)]; };
  // the words of the classes `other` targets name none of those left
  absl::flat_hash_set<std::string_view> other_words;
  for (int k = 0; k < static_cast<int>(words_.size()); ++k) {
    if (of_other(k))
      other_words.insert(words_[static_cast<size_t>(k)].begin(), words_[static_cast<size_t>(k)].end());
  }
  auto a = targets_.find(action);
  if (a == targets_.end()) return false;
  for (int k = 0; k < static_cast<int>(words_.size()); ++k) {
    if (of_other(k) || !a->second[static_cast<size_t>(k)]) continue;
    for (const std::string& w : words_[static_cast<size_t>(k)]) {
      if (words.contains(w) && !other_words.contains(w)) return true;
    }
  }
  return false;
}

}  // namespace embert::policy
