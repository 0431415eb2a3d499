#include "embert/model/tokenizer.h"

#include <algorithm>
#include <cstdint>
#include <fstream>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace embert::model {
namespace {

#include "unicode_tables.inc"

template <size_t N>
bool InRanges(const CodeRange (&table)[N], uint32_t cp) {
  auto it = std::upper_bound(std::begin(table), std::end(table), cp,
                             [](uint32_t c, const CodeRange& r) { return c < r.lo; });
  return it != std::begin(table) && cp <= (it - 1)->hi;
}

bool IsCjk(uint32_t cp) {
  return (cp >= 0x4E00 && cp <= 0x9FFF) || (cp >= 0x3400 && cp <= 0x4DBF) ||
         (cp >= 0x20000 && cp <= 0x2A6DF) || (cp >= 0x2A700 && cp <= 0x2B73F) ||
         (cp >= 0x2B740 && cp <= 0x2B81F) || (cp >= 0x2B820 && cp <= 0x2CEAF) ||
         (cp >= 0xF900 && cp <= 0xFAFF) || (cp >= 0x2F800 && cp <= 0x2FA1F);
}

// decodes UTF-8; invalid sequences give U+FFFD (which the cleaner drops)
std::vector<uint32_t> DecodeUtf8(std::string_view s) {
  std::vector<uint32_t> out;
  out.reserve(s.size());
  size_t i = 0;
  while (i < s.size()) {
    const auto b = static_cast<uint8_t>(s[i]);
    int len = 0;
    uint32_t cp = 0;
    if (b < 0x80) {
      len = 1, cp = b;
    } else if ((b & 0xE0) == 0xC0) {
      len = 2, cp = b & 0x1F;
    } else if ((b & 0xF0) == 0xE0) {
      len = 3, cp = b & 0x0F;
    } else if ((b & 0xF8) == 0xF0) {
      len = 4, cp = b & 0x07;
    } else {
      out.push_back(0xFFFD);
      ++i;
      continue;
    }
    bool ok = i + len <= s.size();
    for (int k = 1; ok && k < len; ++k) {
      const auto c = static_cast<uint8_t>(s[i + k]);
      ok = (c & 0xC0) == 0x80;
      cp = (cp << 6) | (c & 0x3F);
    }
    static constexpr uint32_t kMin[] = {0, 0, 0x80, 0x800, 0x10000};
    if (!ok || cp < kMin[len] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) {
      out.push_back(0xFFFD);
      ++i;
      continue;
    }
    out.push_back(cp);
    i += len;
  }
  return out;
}

void AppendUtf8(uint32_t cp, std::string* out) {
  if (cp < 0x80) {
    out->push_back(static_cast<char>(cp));
  } else if (cp < 0x800) {
    out->push_back(static_cast<char>(0xC0 | (cp >> 6)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else if (cp < 0x10000) {
    out->push_back(static_cast<char>(0xE0 | (cp >> 12)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else {
    out->push_back(static_cast<char>(0xF0 | (cp >> 18)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  }
}

// lower-case, NFD, drop nonspacing marks: one code point to zero or more
void Fold(uint32_t cp, std::vector<uint32_t>* out) {
  if (cp >= 0xAC00 && cp <= 0xD7A3) {
    // Hangul syllable: algorithmic decomposition into conjoining jamo
    const uint32_t s = cp - 0xAC00;
    out->push_back(0x1100 + s / 588);
    out->push_back(0x1161 + (s % 588) / 28);
    if (s % 28 != 0) out->push_back(0x11A7 + s % 28);
    return;
  }
  auto it = std::lower_bound(std::begin(kFold), std::end(kFold), cp,
                             [](const FoldEntry& e, uint32_t c) { return e.cp < c; });
  if (it == std::end(kFold) || it->cp != cp) {
    out->push_back(cp);
    return;
  }
  for (uint32_t k = 0; k < it->length; ++k) out->push_back(kFoldPool[it->offset + k]);
}

}  // namespace

absl::StatusOr<Tokenizer> Tokenizer::FromVocab(std::vector<std::string> tokens) {
  Tokenizer t;
  t.tokens_ = std::move(tokens);
  t.ids_.reserve(t.tokens_.size());
  for (size_t i = 0; i < t.tokens_.size(); ++i) {
    // as HuggingFace: a repeated token keeps its last line
    t.ids_[t.tokens_[i]] = static_cast<int>(i);
  }
  for (const char* special : {"[UNK]", "[CLS]", "[SEP]"}) {
    if (!t.ids_.contains(special))
      return absl::InvalidArgumentError(absl::StrCat("vocab: missing ", special));
  }
  t.unk_ = t.ids_["[UNK]"];
  t.cls_ = t.ids_["[CLS]"];
  t.sep_ = t.ids_["[SEP]"];
  return t;
}

absl::StatusOr<Tokenizer> Tokenizer::FromVocabFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open ", path));
  std::vector<std::string> tokens;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    tokens.push_back(line);
  }
  auto t = FromVocab(std::move(tokens));
  if (!t.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ": ", t.status().message()));
  return t;
}

std::vector<std::string> Tokenizer::BasicTokenize(std::string_view text) {
  // clean and split on whitespace, with CJK characters as their own words
  std::vector<std::vector<uint32_t>> words(1);
  for (uint32_t cp : DecodeUtf8(text)) {
    if (cp == 0 || cp == 0xFFFD || InRanges(kControl, cp)) continue;
    if (InRanges(kWhitespace, cp)) {
      if (!words.back().empty()) words.emplace_back();
    } else if (IsCjk(cp)) {
      if (!words.back().empty()) words.emplace_back();
      words.back().push_back(cp);
      words.emplace_back();
    } else {
      words.back().push_back(cp);
    }
  }
  // fold each word, then split off punctuation
  std::vector<std::string> out;
  std::vector<uint32_t> folded;
  for (const auto& w : words) {
    if (w.empty()) continue;
    folded.clear();
    for (uint32_t cp : w) Fold(cp, &folded);
    std::string cur;
    for (uint32_t cp : folded) {
      if (InRanges(kPunctuation, cp)) {
        if (!cur.empty()) out.push_back(std::move(cur));
        cur.clear();
        std::string p;
        AppendUtf8(cp, &p);
        out.push_back(std::move(p));
      } else {
        AppendUtf8(cp, &cur);
      }
    }
    if (!cur.empty()) out.push_back(std::move(cur));
  }
  return out;
}

void Tokenizer::WordPiece(const std::string& word, std::vector<int>* out) const {
  // code point boundaries of the word
  std::vector<size_t> bounds;
  for (size_t i = 0; i < word.size(); ++i) {
    if ((static_cast<uint8_t>(word[i]) & 0xC0) != 0x80) bounds.push_back(i);
  }
  bounds.push_back(word.size());
  const size_t chars = bounds.size() - 1;
  if (chars > static_cast<size_t>(kMaxCharsPerWord)) {
    out->push_back(unk_);
    return;
  }
  const size_t mark = out->size();
  std::string piece;
  size_t start = 0;
  while (start < chars) {
    size_t end = chars;
    int found = -1;
    while (start < end) {
      piece.assign(start == 0 ? "" : "##");
      piece.append(word, bounds[start], bounds[end] - bounds[start]);
      auto it = ids_.find(piece);
      if (it != ids_.end()) {
        found = it->second;
        break;
      }
      --end;
    }
    if (found < 0) {
      out->resize(mark);
      out->push_back(unk_);
      return;
    }
    out->push_back(found);
    start = end;
  }
}

std::vector<int> Tokenizer::Encode(std::string_view text) const {
  std::vector<int> ids;
  for (const std::string& w : BasicTokenize(text)) WordPiece(w, &ids);
  return ids;
}

std::vector<std::string> Tokenizer::Tokenize(std::string_view text) const {
  std::vector<std::string> out;
  for (int id : Encode(text)) out.push_back(tokens_[id]);
  return out;
}

EncodedPair Tokenizer::EncodePair(std::string_view goal, std::string_view instruction, int max_len) const {
  std::vector<int> g = Encode(goal);
  std::vector<int> ins = Encode(instruction);
  const size_t budget = static_cast<size_t>(std::max(max_len, 3) - 3);
  while (g.size() + ins.size() > budget) {
    if (g.size() > ins.size()) {
      g.pop_back();
    } else {
      ins.pop_back();
    }
  }
  EncodedPair p;
  p.ids.reserve(g.size() + ins.size() + 3);
  p.ids.push_back(cls_);
  p.ids.insert(p.ids.end(), g.begin(), g.end());
  p.ids.push_back(sep_);
  p.ids.insert(p.ids.end(), ins.begin(), ins.end());
  p.ids.push_back(sep_);
  p.type_ids.assign(p.ids.size(), 1);
  std::fill(p.type_ids.begin(), p.type_ids.begin() + static_cast<long>(g.size() + 2), 0);
  return p;
}

}  // namespace embert::model
