#include "embert/model/tokenizer.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "nlohmann/json.hpp"

namespace embert::model {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;

Tokenizer Make(std::vector<std::string> vocab) {
  auto t = Tokenizer::FromVocab(std::move(vocab));
  EXPECT_TRUE(t.ok()) << t.status();
  return std::move(*t);
}

TEST(BasicTokenizerTest, LowerCasesAndSplitsPunctuation) {
  EXPECT_THAT(Tokenizer::BasicTokenize(" \tHeLLo!how  \n Are yoU?  "),
              ElementsAre("hello", "!", "how", "are", "you", "?"));
}

TEST(BasicTokenizerTest, StripsAccents) {
  EXPECT_THAT(Tokenizer::BasicTokenize(" \tH\u00E4LLo!how  \n Are yoU?  "),
              ElementsAre("hallo", "!", "how", "are", "you", "?"));
  EXPECT_THAT(Tokenizer::BasicTokenize("H\u00E9llo"), ElementsAre("hello"));
  EXPECT_THAT(Tokenizer::BasicTokenize("Cr\u00E8me BR\u00DBL\u00C9E na\u00EFve \u00C5ngstr\u00F6m"),
              ElementsAre("creme", "brulee", "naive", "angstrom"));
  // a decomposed accent (e + combining acute) is stripped too
  EXPECT_THAT(Tokenizer::BasicTokenize("cafe\u0301"), ElementsAre("cafe"));
}

TEST(BasicTokenizerTest, SplitsCjkCharacters) {
  EXPECT_THAT(Tokenizer::BasicTokenize("ah\u535A\u63A8zz"), ElementsAre("ah", "\u535A", "\u63A8", "zz"));
  EXPECT_THAT(Tokenizer::BasicTokenize("\u4F60\u597D world"), ElementsAre("\u4F60", "\u597D", "world"));
}

TEST(BasicTokenizerTest, DropsControlCharactersAndInvalidUtf8) {
  EXPECT_THAT(Tokenizer::BasicTokenize("a\u0005b\u00ADc"), ElementsAre("abc"));
  EXPECT_THAT(Tokenizer::BasicTokenize(std::string("ok\xff\xfe go\0x", 10)), ElementsAre("ok", "gox"));
  EXPECT_THAT(Tokenizer::BasicTokenize("tab\there\u00A0nbsp\u3000ideo"),
              ElementsAre("tab", "here", "nbsp", "ideo"));
  EXPECT_THAT(Tokenizer::BasicTokenize(" \t\n "), IsEmpty());
}

TEST(BasicTokenizerTest, NonAsciiPunctuationAndSymbols) {
  EXPECT_THAT(Tokenizer::BasicTokenize("\u00BFqu\u00E9? \u201Cyes\u201D\u2026"),
              ElementsAre("\u00BF", "que", "?", "\u201C", "yes", "\u201D", "\u2026"));
  // '$' and '^' are punctuation to BERT (ASCII ranges) though Unicode calls them symbols
  EXPECT_THAT(Tokenizer::BasicTokenize("a$b^c"), ElementsAre("a", "$", "b", "^", "c"));
}

TEST(WordPieceTest, BertReferenceCases) {
  Tokenizer t = Make({"[UNK]", "[CLS]", "[SEP]", "want", "##want", "##ed", "wa", "un", "runn", "##ing", ","});
  EXPECT_THAT(t.Tokenize(""), IsEmpty());
  EXPECT_THAT(t.Tokenize("unwanted running"), ElementsAre("un", "##want", "##ed", "runn", "##ing"));
  EXPECT_THAT(t.Tokenize("unwantedX running"), ElementsAre("[UNK]", "runn", "##ing"));
  EXPECT_THAT(t.Tokenize("UNwant\u00E9d,running"), ElementsAre("un", "##want", "##ed", ",", "runn", "##ing"));
}

TEST(WordPieceTest, OverLongWordsBecomeUnk) {
  Tokenizer t = Make({"[UNK]", "[CLS]", "[SEP]", "a", "##a"});
  EXPECT_EQ(t.Tokenize(std::string(100, 'a')).size(), 100u);
  EXPECT_THAT(t.Tokenize(std::string(101, 'a')), ElementsAre("[UNK]"));
  // the limit counts code points, not bytes
  Tokenizer u = Make({"[UNK]", "[CLS]", "[SEP]", "\u00FE", "##\u00FE"});
  std::string thorns;
  for (int i = 0; i < 100; ++i) thorns += "\u00FE";
  EXPECT_EQ(u.Tokenize(thorns).size(), 100u);
}

TEST(WordPieceTest, VocabNeedsSpecialTokens) {
  EXPECT_FALSE(Tokenizer::FromVocab({"[UNK]", "[CLS]"}).ok());
  EXPECT_EQ(Tokenizer::FromVocabFile("/nonexistent/vocab.txt").status().code(), absl::StatusCode::kNotFound);
}

TEST(EncodePairTest, MarkersTypesAndTruncation) {
  Tokenizer t = Make({"[UNK]", "[CLS]", "[SEP]", "go", "left", "now", "a", "b"});
  EncodedPair p = t.EncodePair("go left", "now", 16);
  EXPECT_THAT(p.ids, ElementsAre(1, 3, 4, 2, 5, 2));
  EXPECT_THAT(p.type_ids, ElementsAre(0, 0, 0, 0, 1, 1));
  // 6 goal + 2 instruction tokens into 8: the longer goal loses its last tokens first
  EncodedPair q = t.EncodePair("a a a a a a", "b b", 8);
  EXPECT_THAT(q.ids, ElementsAre(1, 6, 6, 6, 2, 7, 7, 2));
  EXPECT_THAT(q.type_ids, ElementsAre(0, 0, 0, 0, 0, 1, 1, 1));
  EncodedPair r = t.EncodePair("a a", "b b b b b b b", 8);
  EXPECT_THAT(r.ids, ElementsAre(1, 6, 6, 2, 7, 7, 7, 2));
  EncodedPair tiny = t.EncodePair("a a", "b b", 3);
  EXPECT_THAT(tiny.ids, ElementsAre(1, 2, 2));
}

// 200 step and goal instructions from ALFRED valid_seen
std::vector<std::string> AlfredInstructions() {
  std::vector<std::string> out;
  const std::filesystem::path root = std::filesystem::path(EMBERT_ALFRED_DIR) / "json_2.1.0" / "valid_seen";
  if (!std::filesystem::exists(root)) return out;
  std::vector<std::filesystem::path> files;
  for (const auto& task : std::filesystem::directory_iterator(root)) {
    for (const auto& trial : std::filesystem::directory_iterator(task.path())) {
      if (std::filesystem::exists(trial.path() / "traj_data.json"))
        files.push_back(trial.path() / "traj_data.json");
    }
  }
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    std::ifstream in(f);
    const auto j = nlohmann::json::parse(in, nullptr, false);
    if (j.is_discarded()) continue;
    for (const auto& ann : j["turk_annotations"]["anns"]) {
      out.push_back(ann["task_desc"].get<std::string>());
      for (const auto& d : ann["high_descs"]) out.push_back(d.get<std::string>());
      if (out.size() >= 200) return out;
    }
  }
  return out;
}

// joins word pieces back into words
std::vector<std::string> Detokenize(const std::vector<std::string>& pieces) {
  std::vector<std::string> words;
  for (const std::string& p : pieces) {
    if (p.rfind("##", 0) == 0 && !words.empty()) {
      words.back() += p.substr(2);
    } else {
      words.push_back(p);
    }
  }
  return words;
}

TEST(AlfredTokenizerTest, TwoHundredInstructionsRoundTripWithoutUnk) {
  const std::vector<std::string> texts = AlfredInstructions();
  ASSERT_EQ(texts.size(), 200u) << "ALFRED data missing under " << EMBERT_ALFRED_DIR;
  // vocab: short words whole, every character alone and as a continuation, so
  // that longer words must be split into pieces
  std::set<std::string> pieces;
  for (const std::string& text : texts) {
    for (const std::string& w : Tokenizer::BasicTokenize(text)) {
      if (w.size() <= 4) pieces.insert(w);
      for (size_t i = 0; i < w.size();) {
        size_t n = 1;
        while (i + n < w.size() && (static_cast<unsigned char>(w[i + n]) & 0xC0) == 0x80) ++n;
        pieces.insert(w.substr(i, n));
        pieces.insert("##" + w.substr(i, n));
        i += n;
      }
    }
  }
  std::vector<std::string> vocab = {"[PAD]", "[UNK]", "[CLS]", "[SEP]"};
  vocab.insert(vocab.end(), pieces.begin(), pieces.end());
  Tokenizer t = Make(vocab);
  size_t split_words = 0;
  for (const std::string& text : texts) {
    const std::vector<std::string> toks = t.Tokenize(text);
    EXPECT_EQ(std::count(toks.begin(), toks.end(), "[UNK]"), 0) << text;
    EXPECT_EQ(Detokenize(toks), Tokenizer::BasicTokenize(text)) << text;
    split_words +=
        std::count_if(toks.begin(), toks.end(), [](const std::string& p) { return p.rfind("##", 0) == 0; });
  }
  EXPECT_GT(split_words, 500u);  // the pieces path was exercised
}

}  // namespace
}  // namespace embert::model
