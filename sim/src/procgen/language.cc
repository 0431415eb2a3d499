// Goal and step-by-step instruction templates.
#include "embert/sim/procgen/language.h"

#include <cctype>
#include <cmath>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "geometry.h"

namespace embert::sim::procgen {
namespace {

using C = ObjectClass;
constexpr double kPi = 3.14159265358979323846;

std::string Article(const std::string& w) {
  return (!w.empty() && std::string("aeiou").find(w[0]) != std::string::npos) ? "an " + w : "a " + w;
}

std::string Plural(const std::string& w) {
  if (w.size() >= 5 && w.substr(w.size() - 5) == "knife") return w.substr(0, w.size() - 2) + "ves";
  if (w == "keys" || w == "toilet paper" || w == "lettuce" || w == "bread") return w;
  const char last = w.empty() ? ' ' : w.back();
  if (last == 's' || last == 'x' ||
      (w.size() > 1 && (w.substr(w.size() - 2) == "ch" || w.substr(w.size() - 2) == "sh"))) {
    return w + "es";
  }
  return w + "s";
}

// "in" for things with an inside, "on" for surfaces
std::string Prep(ObjectClass r) {
  switch (r) {
    case C::kFridge:
    case C::kMicrowave:
    case C::kCabinet:
    case C::kDrawer:
    case C::kSinkBasin:
    case C::kBathtubBasin:
    case C::kGarbageCan:
    case C::kLaundryHamper:
    case C::kBowl:
    case C::kPot:
    case C::kPan:
    case C::kCup:
    case C::kMug:
    case C::kBox:
    case C::kSafe:
    case C::kToilet:
      return "in";
    default:
      return "on";
  }
}

class Writer {
 public:
  Writer(const SceneSpec& scene, const TaskSpec& task, const ExpertPlan& plan, uint64_t seed)
      : scene_(scene), task_(task), plan_(plan), rng_(seed) {}

  Annotation Write() {
    Annotation a;
    a.task_desc = Sentence(Goal());
    for (size_t i = 0; i < plan_.high.size(); ++i) {
      if (plan_.high[i].type == SubgoalType::kNoOp) continue;
      a.high_descs.push_back(Sentence(Step(static_cast<int>(i))));
    }
    return a;
  }

 private:
  const std::string& Pick(const std::vector<std::string>& v) { return rng_.Pick(v); }

  static std::string Sentence(std::string s) {
    if (!s.empty()) s[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(s[0])));
    return s + ".";
  }

  const ObjectSpec* Find(const std::string& id) const {
    for (const ObjectSpec& o : scene_.objects) {
      if (o.id == id) return &o;
    }
    return nullptr;
  }

  std::string Goal() {
    const std::string o = task_.sliced ? "slice of " + ClassWord(task_.object) : ClassWord(task_.object);
    const std::string p = ClassWord(task_.parent), in = Prep(task_.parent);
    switch (task_.type) {
      case TaskType::kPickAndPlaceSimple:
        return absl::StrReplaceAll(Pick({"put $ao $in the $p", "place $ao $in the $p", "move $ao to the $p"}),
                                   {{"$ao", Article(o)}, {"$in", in}, {"$p", p}});
      case TaskType::kPickTwoObjAndPlace:
        return absl::StrReplaceAll(
            Pick({"put two $os $in the $p", "place both $os $in the $p", "move two $os to the $p"}),
            {{"$os", Plural(o)}, {"$in", in}, {"$p", p}});
      case TaskType::kLookAtObjInLight:
        return absl::StrReplaceAll(Pick({"look at $ao under the $l", "examine $ao by the light of the $l",
                                         "hold $ao and turn on the $l to look at it"}),
                                   {{"$ao", Article(o)}, {"$l", ClassWord(task_.toggle)}});
      case TaskType::kPickCleanThenPlaceInRecep:
        return absl::StrReplaceAll(Pick({"put a clean $o $in the $p", "wash $ao and put it $in the $p",
                                         "rinse off $ao and place it $in the $p"}),
                                   {{"$ao", Article(o)}, {"$o", o}, {"$in", in}, {"$p", p}});
      case TaskType::kPickHeatThenPlaceInRecep:
        return absl::StrReplaceAll(Pick({"put a heated $o $in the $p", "heat $ao and put it $in the $p",
                                         "place a warm $o $in the $p"}),
                                   {{"$ao", Article(o)}, {"$o", o}, {"$in", in}, {"$p", p}});
      case TaskType::kPickCoolThenPlaceInRecep:
        return absl::StrReplaceAll(Pick({"put a chilled $o $in the $p", "cool $ao and put it $in the $p",
                                         "place a cold $o $in the $p"}),
                                   {{"$ao", Article(o)}, {"$o", o}, {"$in", in}, {"$p", p}});
      case TaskType::kPickAndPlaceWithMovableRecep:
        return absl::StrReplaceAll(
            Pick({"put $am with $ao in it $in the $p", "move $ao in $am to the $p",
                  "place $ao in $am and put it $in the $p"}),
            {{"$am", Article(ClassWord(task_.mrecep))}, {"$ao", Article(o)}, {"$in", in}, {"$p", p}});
    }
    return "";
  }

  // "to the right of the stove", from the pose the agent ends in; "" if nothing stands beside it
  std::string Relation(const ObjectSpec& dest, const AgentPose& pose) {
    const double t = pose.yaw * kPi / 180.0;
    const double rx = std::cos(t), rz = -std::sin(t);
    const ObjectSpec* best = nullptr;
    double best_d = 1e9;
    for (const ObjectSpec& o : scene_.objects) {
      if (HasFlags(o.cls, kPickupable) || o.parent_id == dest.id || dest.parent_id == o.id || &o == &dest)
        continue;
      if (ClassWord(o.cls) == ClassWord(dest.cls) || o.cls == C::kFaucet || o.cls == C::kStoveBurner ||
          o.cls == C::kCabinet || o.cls == C::kSink) {
        continue;
      }
      const double dx = o.center.x - dest.center.x, dz = o.center.z - dest.center.z;
      const double d = std::sqrt(dx * dx + dz * dz);
      if (d < best_d && d < 2.5) best = &o, best_d = d;
    }
    if (best == nullptr) return "";
    const double side = (best->center.x - dest.center.x) * rx + (best->center.z - dest.center.z) * rz;
    if (std::abs(side) < 0.3) return "";
    // the landmark lies to the right: the destination is to its left
    return absl::StrCat(side > 0 ? "to the left of the " : "to the right of the ", ClassWord(best->cls));
  }

  std::string Goto(const Subgoal& g, int idx) {
    std::vector<ActionType> nav;
    for (const LowAction& a : plan_.low) {
      if (a.high_idx == idx) nav.push_back(a.type);
    }
    // the first turn, the moves, and the turns between moves
    int turn0 = 0;
    size_t i = 0;
    for (; i < nav.size() && nav[i] != ActionType::kMoveAhead; ++i) {
      if (nav[i] == ActionType::kRotateLeft) turn0 += 3;
      if (nav[i] == ActionType::kRotateRight) turn0 += 1;
    }
    int moves = 0, later = 0, pending = 0;
    std::string later_dir;
    for (; i < nav.size(); ++i) {
      if (nav[i] == ActionType::kMoveAhead) {
        ++moves;
        if (pending % 4 != 0) {
          ++later;
          if (later_dir.empty())
            later_dir = pending % 4 == 1 ? "right" : pending % 4 == 3 ? "left" : "around";
        }
        pending = 0;
      }
      if (nav[i] == ActionType::kRotateLeft) pending += 3;
      if (nav[i] == ActionType::kRotateRight) pending += 1;
    }
    const std::string final_turn = pending % 4 == 1   ? "right"
                                   : pending % 4 == 3 ? "left"
                                   : pending % 4 == 2 ? "around"
                                                      : "";
    const ObjectSpec* dest = Find(g.place_id);
    const std::string noun = dest != nullptr ? ClassWord(dest->cls) : "spot";
    std::string where = "the " + noun;
    if (dest != nullptr && rng_.Chance(0.7)) {
      const std::string rel = Relation(*dest, g.end);
      if (!rel.empty()) where += " " + rel;
    }
    std::string out;
    const int t0 = turn0 % 4;
    if (t0 != 0) out = t0 == 1 ? "turn right" : t0 == 3 ? "turn left" : "turn around";
    if (moves == 0) {
      if (out.empty()) return absl::StrCat(Pick({"look at ", "face ", "look towards "}), where);
      return absl::StrCat(out, " to face ", where);
    }
    if (!later_dir.empty()) {
      // walk, turn on the way, arrive
      const std::string walk = Pick({"walk forward", "go ahead", "walk straight ahead"});
      out = out.empty() ? walk : absl::StrCat(out, " and ", walk);
      out += absl::StrCat(", then turn ", later_dir, " and ",
                          later > 1 ? Pick({"make your way to ", "find your way to "})
                                    : Pick({"walk to ", "go to ", "head to "}),
                          where);
    } else {
      const std::string walk = moves > 8    ? Pick({"walk across the room", "head across the room"})
                               : moves <= 2 ? Pick({"take a step", "step forward"})
                                            : Pick({"walk", "go", "head"});
      out = out.empty() ? walk : absl::StrCat(out, " and ", walk);
      out += absl::StrCat(" to ", where);
    }
    if (!final_turn.empty()) out += absl::StrCat(", then turn ", final_turn, " to face it");
    return out;
  }

  std::string Step(int idx) {
    const Subgoal& g = plan_.high[static_cast<size_t>(idx)];
    const ObjectSpec* place = Find(g.place_id);
    const std::string place_word = place != nullptr ? ClassWord(place->cls) : "";
    const std::string o = g.args.empty() ? "" : ClassWord(g.args[0]);
    switch (g.type) {
      case SubgoalType::kGotoLocation:
        return Goto(g, idx);
      case SubgoalType::kPickupObject: {
        const std::string verb = Pick({"pick up", "take", "grab"});
        std::string what = HasFlags(g.args[0], kSlice) ? "a " + o : "the " + o;
        if (place == nullptr || place_word == o) return absl::StrCat(verb, " ", what);
        const std::string from = Prep(place->cls) == "in" ? Pick({"from the ", "out of the "})
                                                          : Pick({"from the ", "on the ", "off the "});
        return absl::StrCat(verb, " ", what, " ", from, place_word);
      }
      case SubgoalType::kPutObject: {
        const std::string r = ClassWord(g.args[1]);
        return absl::StrReplaceAll(
            Pick({"put the $o $in the $r", "place the $o $in the $r", "set the $o down $in the $r"}),
            {{"$o", o}, {"$in", Prep(g.args[1])}, {"$r", r}});
      }
      case SubgoalType::kHeatObject:
        return absl::StrReplaceAll(
            Pick({"heat the $o in the microwave", "warm the $o up in the microwave, then take it out",
                  "cook the $o in the microwave and take it back out"}),
            {{"$o", o}});
      case SubgoalType::kCoolObject:
        return absl::StrReplaceAll(
            Pick({"chill the $o in the fridge", "cool the $o in the fridge, then take it out",
                  "put the $o in the fridge to cool it and take it back out"}),
            {{"$o", o}});
      case SubgoalType::kCleanObject:
        return absl::StrReplaceAll(
            Pick({"rinse the $o in the sink", "wash the $o in the sink and pick it back up",
                  "clean the $o under the faucet in the sink"}),
            {{"$o", o}});
      case SubgoalType::kSliceObject:
        return absl::StrReplaceAll(
            Pick({"slice the $o", "cut the $o into slices with the knife", "use the knife to slice the $o"}),
            {{"$o", o}});
      case SubgoalType::kToggleObject:
        return absl::StrReplaceAll(Pick({"turn on the $o", "switch the $o on", "turn the $o on"}),
                                   {{"$o", o}});
      case SubgoalType::kNoOp:
        return "";
    }
    return "";
  }

  const SceneSpec& scene_;
  const TaskSpec& task_;
  const ExpertPlan& plan_;
  Rng rng_;
};

}  // namespace

std::string ClassWord(ObjectClass cls) {
  switch (cls) {
    case C::kAppleSliced:
      return "slice of apple";
    case C::kBreadSliced:
      return "slice of bread";
    case C::kLettuceSliced:
      return "slice of lettuce";
    case C::kPotatoSliced:
      return "slice of potato";
    case C::kTomatoSliced:
      return "slice of tomato";
    case C::kBasketBall:
      return "basketball";
    case C::kBathtubBasin:
      return "bathtub";
    case C::kCD:
      return "cd";
    case C::kCounterTop:
      return "counter";
    case C::kDishSponge:
      return "sponge";
    case C::kGarbageCan:
      return "garbage can";
    case C::kKeyChain:
      return "keys";
    case C::kSinkBasin:
      return "sink";
    case C::kStoveBurner:
      return "stove";
    case C::kTVStand:
      return "tv stand";
    case C::kTelevision:
      return "television";
    case C::kGlassbottle:
      return "glass bottle";
    default:
      break;
  }
  // CamelCase -> "camel case"
  const std::string name = ClassName(cls);
  std::string out;
  for (size_t i = 0; i < name.size(); ++i) {
    const char c = name[i];
    if (std::isupper(static_cast<unsigned char>(c)) && i > 0) out += ' ';
    out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  return out;
}

std::vector<Annotation> DescribeTask(const SceneSpec& scene, const TaskSpec& task, const ExpertPlan& plan,
                                     uint64_t seed, int count) {
  std::vector<Annotation> out;
  for (int i = 0; i < count; ++i) {
    Writer w(scene, task, plan, MixSeed(seed, static_cast<uint64_t>(i)));
    out.push_back(w.Write());
  }
  return out;
}

}  // namespace embert::sim::procgen
