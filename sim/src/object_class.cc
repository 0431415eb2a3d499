// The class table and ALFRED's receptacle rules.
#include "embert/sim/object_class.h"

#include <array>
#include <bitset>
#include <cstring>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace embert::sim {
namespace {

constexpr ObjectClassInfo kTable[] = {{"", 0, {0.0f, 0.0f, 0.0f}},
#define EMBERT_SIM_CLASS_ROW(name, flags, w, h, d) {#name, flags, {w, h, d}},
                                      EMBERT_SIM_OBJECT_CLASSES(EMBERT_SIM_CLASS_ROW)
#undef EMBERT_SIM_CLASS_ROW
};
static_assert(sizeof(kTable) / sizeof(kTable[0]) == kNumObjectClasses);

// groups of pickupables used to write the receptacle rules compactly
constexpr const char* kFood =
    "Apple AppleSliced Bread BreadSliced Egg Lettuce LettuceSliced Potato PotatoSliced Tomato "
    "TomatoSliced";
constexpr const char* kUtensils = "ButterKnife Fork Knife Ladle Spatula Spoon";
constexpr const char* kDishes = "Bowl Cup Mug Plate Pan Pot";
constexpr const char* kSmall =
    "AlarmClock Book CD Candle CellPhone Cloth CreditCard DishSponge KeyChain Pen Pencil "
    "PepperShaker RemoteControl SaltShaker SoapBar SoapBottle SprayBottle Statue TissueBox "
    "ToiletPaper Vase Watch WateringCan WineBottle Glassbottle Newspaper HandTowel "
    "PaperTowelRoll Kettle Box Laptop";
constexpr const char* kLarge =
    "BaseballBat BasketBall TennisRacket Pillow TeddyBear Boots Towel Plunger ScrubBrush";
constexpr const char* kSeat =
    "BasketBall BaseballBat Book Box CellPhone CreditCard KeyChain Laptop Newspaper Pillow "
    "RemoteControl TeddyBear TennisRacket Watch Cloth Boots";
constexpr const char* kWashables =
    "Cloth DishSponge SoapBar SoapBottle HandTowel Glassbottle WineBottle Kettle ScrubBrush "
    "Towel";

struct Rule {
  const char* receptacle;
  std::vector<const char*> groups;
};

std::vector<Rule> Rules() {
  return {
      {"CounterTop", {kFood, kUtensils, kDishes, kSmall, kLarge}},
      {"DiningTable", {kFood, kUtensils, kDishes, kSmall, kLarge}},
      {"SideTable", {kFood, kUtensils, kDishes, kSmall, kLarge}},
      {"CoffeeTable", {kFood, kUtensils, kDishes, kSmall, kLarge}},
      {"Desk", {kFood, kUtensils, kDishes, kSmall, kLarge}},
      {"Dresser", {kFood, kUtensils, kDishes, kSmall, kLarge}},
      {"Shelf", {kFood, kUtensils, kDishes, kSmall, kLarge}},
      {"Cart", {kFood, kUtensils, kDishes, kSmall, kLarge}},
      {"TVStand", {kFood, kUtensils, kDishes, kSmall, kLarge}},
      {"Cabinet", {kFood, kUtensils, kDishes, kSmall, "Towel Plunger ScrubBrush"}},
      {"Drawer", {kFood, kUtensils, kDishes, kSmall, "Towel ScrubBrush"}},
      {"Fridge", {kFood, kUtensils, kDishes, "WineBottle Glassbottle"}},
      {"Microwave", {kFood, "Bowl Cup Mug Plate ButterKnife Knife Fork Spoon"}},
      {"SinkBasin", {kFood, kUtensils, kDishes, kWashables}},
      {"BathtubBasin", {kFood, kUtensils, kDishes, kWashables}},
      {"GarbageCan",
       {kFood,
        "CD Cloth CreditCard DishSponge HandTowel Newspaper Pen Pencil SoapBar SoapBottle "
        "SprayBottle TissueBox ToiletPaper WineBottle Glassbottle Knife ButterKnife "
        "PaperTowelRoll Candle"}},
      {"StoveBurner", {"Kettle Pan Pot"}},
      {"CoffeeMachine", {"Mug Cup"}},
      {"Toaster", {"BreadSliced"}},
      {"Sofa", {kSeat}},
      {"ArmChair", {kSeat}},
      {"Bed", {kSeat}},
      {"Ottoman", {kSeat}},
      {"Toilet",
       {"Candle Cloth DishSponge HandTowel SoapBar SoapBottle SprayBottle TissueBox "
        "ToiletPaper Newspaper ScrubBrush"}},
      {"ToiletPaperHanger", {"ToiletPaper PaperTowelRoll"}},
      {"TowelHolder", {"Towel"}},
      {"HandTowelHolder", {"HandTowel"}},
      {"Safe", {"CD CellPhone CreditCard KeyChain Statue Vase Watch"}},
      {"LaundryHamper", {"Cloth Towel HandTowel"}},
      {"Box",
       {"Book Candle CD CellPhone CreditCard KeyChain Pen Pencil RemoteControl Statue "
        "TissueBox Vase Watch SoapBar AlarmClock"}},
      {"Bowl",
       {kFood, kUtensils,
        "CD CellPhone CreditCard DishSponge KeyChain Pen Pencil RemoteControl Watch Candle"}},
      {"Plate",
       {kFood, kUtensils,
        "Candle CellPhone CreditCard DishSponge KeyChain Pen Pencil TissueBox Watch SaltShaker "
        "PepperShaker"}},
      {"Pan", {kFood, kUtensils, "DishSponge"}},
      {"Pot", {kFood, kUtensils, "DishSponge"}},
      {"Cup", {"ButterKnife Fork Knife Spoon Pen Pencil"}},
      {"Mug", {"ButterKnife Fork Knife Spoon Pen Pencil"}},
  };
}

// allowed[receptacle][object], built once from Rules()
using ContainTable = std::array<std::bitset<kNumObjectClasses>, kNumObjectClasses>;

ContainTable BuildContainTable() {
  ContainTable t{};
  for (const Rule& rule : Rules()) {
    auto r = ClassFromName(rule.receptacle);
    if (!r.ok()) continue;
    for (const char* group : rule.groups) {
      for (absl::string_view name : absl::StrSplit(group, ' ', absl::SkipEmpty())) {
        auto o = ClassFromName(name);
        if (o.ok() && *o != *r) t[static_cast<int>(*r)].set(static_cast<int>(*o));
      }
    }
  }
  return t;
}

}  // namespace

const ObjectClassInfo& ClassInfo(ObjectClass c) {
  const int i = static_cast<int>(c);
  if (i <= 0 || i >= kNumObjectClasses) return kTable[0];
  return kTable[i];
}

const char* ClassName(ObjectClass c) { return ClassInfo(c).name; }

bool HasFlags(ObjectClass c, uint32_t flags) {
  return c != ObjectClass::kNone && (ClassInfo(c).flags & flags) == flags;
}

absl::StatusOr<ObjectClass> ClassFromName(absl::string_view name) {
  // linear search over ~120 short names; called at import time only
  for (int i = 1; i < kNumObjectClasses; ++i) {
    if (name == kTable[i].name) return static_cast<ObjectClass>(i);
  }
  return absl::NotFoundError(
      absl::StrCat("unknown object class \"", std::string(name.data(), name.size()), "\""));
}

bool CanContain(ObjectClass receptacle, ObjectClass object) {
  static const ContainTable* table = new ContainTable(BuildContainTable());
  if (!HasFlags(receptacle, kReceptacle) || !HasFlags(object, kPickupable)) return false;
  return (*table)[static_cast<int>(receptacle)].test(static_cast<int>(object));
}

ObjectClass SliceClassOf(ObjectClass whole) {
  switch (whole) {
    case ObjectClass::kApple:
      return ObjectClass::kAppleSliced;
    case ObjectClass::kBread:
      return ObjectClass::kBreadSliced;
    case ObjectClass::kLettuce:
      return ObjectClass::kLettuceSliced;
    case ObjectClass::kPotato:
      return ObjectClass::kPotatoSliced;
    case ObjectClass::kTomato:
      return ObjectClass::kTomatoSliced;
    default:
      return ObjectClass::kNone;
  }
}

int SliceCount(ObjectClass whole) {
  // THOR's piece counts; ALFRED's expert names pieces up to these indices
  switch (whole) {
    case ObjectClass::kApple:
      return 4;
    case ObjectClass::kBread:
      return 10;
    case ObjectClass::kLettuce:
      return 8;
    case ObjectClass::kPotato:
      return 9;
    case ObjectClass::kTomato:
      return 8;
    default:
      return 0;
  }
}

}  // namespace embert::sim
