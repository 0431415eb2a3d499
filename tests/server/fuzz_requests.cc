// Fuzz target (deterministic, no libFuzzer): wire bytes of Step and
// CreateSession requests and config JSON text, from seeds plus thousands of
// mutations, go through parsing, validation and conversion; nothing may crash,
// and whatever validation accepts must convert to a well-formed model input.
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "embert/client/random_panorama.h"
#include "google/protobuf/stubs/logging.h"
#include "embert/server/config.h"
#include "embert/panorama/panorama.h"
#include "embert/server/convert.h"
#include "embert/server/validate.h"

namespace {

using embert::model::ModelConfig;
namespace server = embert::server;
namespace v1 = embert::v1;

std::string Mutate(const std::string& seed, const std::vector<std::string>& corpus,
                   std::mt19937_64& rng) {
  std::string s = seed;
  int edits = 1 + static_cast<int>(rng() % 4);
  for (int e = 0; e < edits; ++e) {
    switch (rng() % 6) {
      case 0:  // flip a bit
        if (!s.empty()) s[rng() % s.size()] ^= static_cast<char>(1 << (rng() % 8));
        break;
      case 1:  // truncate
        if (!s.empty()) s.resize(rng() % s.size());
        break;
      case 2: {  // splice in a piece of another input
        const std::string& o = corpus[rng() % corpus.size()];
        if (o.empty()) break;
        size_t from = rng() % o.size(), len = rng() % (o.size() - from + 1);
        s.insert(s.empty() ? 0 : rng() % s.size(), o.substr(from, len));
        break;
      }
      case 3: {  // a huge varint or float
        static const std::string kHuge[] = {std::string("\xff\xff\xff\xff\xff\xff\xff\xff\xff\x01", 10),
                                            std::string("\x00\x00\x80\x7f", 4),
                                            std::string("\x00\x00\xc0\x7f", 4),
                                            "1e39", "-1", "99999999999999999999"};
        s.insert(s.empty() ? 0 : rng() % s.size(), kHuge[rng() % 6]);
        break;
      }
      case 4:  // overwrite a byte
        if (!s.empty()) s[rng() % s.size()] = static_cast<char>(rng());
        break;
      default:  // duplicate a range (repeated fields grow)
        if (!s.empty()) {
          size_t from = rng() % s.size(), len = rng() % (s.size() - from + 1);
          s.insert(from, s.substr(from, len));
        }
        break;
    }
  }
  return s;
}

// returns false when an accepted request does not convert sanely
bool CheckStep(const std::string& bytes, const server::ServerConfig& sc, const ModelConfig& mc) {
  v1::StepRequest r;
  if (!r.ParseFromString(bytes)) return true;
  if (!server::ValidateStepRequest(r, sc, mc).ok()) return true;
  embert::panorama::PanoramaInput in;
  embert::panorama::PanoramaToStepInput(r.panorama(), &in);
  for (int v = 0; v < 4; ++v) {
    if (static_cast<int>(in.input.views[v].detections.size()) > mc.objects_per_view[v]) return false;
    for (const auto& d : in.input.views[v].detections) {
      if (!(d.x1 <= d.x2 && d.y1 <= d.y2 && d.score >= 0 && d.score <= 1)) return false;
      if (d.features == nullptr && mc.visual_feature_dim > 0) return false;
    }
  }
  embert::model::StepOutput out;
  out.action = static_cast<int>(bytes.size() % 13);
  out.object = {0, static_cast<int>(in.input.views[0].detections.size()) - 1, 0.5f};
  embert::policy::Decision d;
  d.action = out.action;
  d.object = out.object;
  d.revisions.push_back({"obstacle", "next_move", out.action, out.object});
  v1::StepResponse resp;
  server::StepOutputToResponse(out, d, r.panorama(), mc, {"a", "stop."}, true, &resp);
  embert::policy::Outcome outcome;
  (void)server::OutcomeFromRequest(r, mc, &outcome);
  return true;
}

}  // namespace

int main() {
  // invalid UTF-8 in mutated strings is expected; keep the output readable
  google::protobuf::SetLogHandler(nullptr);
  ModelConfig mc;
  mc.actions = ModelConfig::AlfredActions();
  mc.visual_feature_dim = 6;
  mc.objects_per_view = {4, 2, 2, 2};
  server::ServerConfig sc;
  sc.model_dir = "m";

  std::mt19937_64 rng(20261214);
  embert::client::PanoramaShape shape;
  shape.feature_dim = mc.visual_feature_dim;
  shape.max_per_view = mc.objects_per_view;
  std::vector<std::string> corpus;
  for (int i = 0; i < 8; ++i) {
    v1::StepRequest r;
    r.set_session_id(std::string(32, 'a'));
    *r.mutable_panorama() = embert::client::RandomPanorama(shape, rng, i % 2 == 0);
    if (i % 3 == 0) r.mutable_last_action_result()->set_action(v1::ACTION_PICKUP_OBJECT);
    corpus.push_back(r.SerializeAsString());
  }
  v1::CreateSessionRequest c;
  c.set_goal("put the apple in the fridge.");
  c.add_instructions("walk left.");
  c.mutable_options()->set_idle_timeout_s(5);
  corpus.push_back(c.SerializeAsString());
  const std::string json = server::ServerConfigToJson(sc);
  corpus.push_back(json);

  int accepted = 0;
  const int kRounds = 20000;
  for (int i = 0; i < kRounds; ++i) {
    const std::string& seed = corpus[rng() % corpus.size()];
    std::string bytes = Mutate(seed, corpus, rng);
    if (!CheckStep(bytes, sc, mc)) {
      std::fprintf(stderr, "round %d: accepted request converted badly\n", i);
      return 1;
    }
    v1::StepRequest probe;
    if (probe.ParseFromString(bytes) && server::ValidateStepRequest(probe, sc, mc).ok()) ++accepted;
    v1::CreateSessionRequest cr;
    if (cr.ParseFromString(bytes)) (void)server::ValidateCreateSession(cr, sc);
    auto parsed = server::ParseServerConfigJson(Mutate(json, corpus, rng));
    if (parsed.ok()) (void)parsed->Validate();
  }
  // seeds themselves must pass, or the fuzzer explores nothing
  for (size_t i = 0; i + 2 < corpus.size(); ++i) {
    v1::StepRequest r;
    if (!r.ParseFromString(corpus[i]) || !server::ValidateStepRequest(r, sc, mc).ok()) {
      std::fprintf(stderr, "seed %zu is not a valid request\n", i);
      return 1;
    }
  }
  std::printf("fuzz_requests: %d rounds, %d mutated Step requests accepted\n", kRounds, accepted);
  return 0;
}
