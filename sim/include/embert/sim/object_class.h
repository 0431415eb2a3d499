// ALFRED's object and receptacle classes and their fixed properties
// (DESIGN §4). One table, indexed by ObjectClass; names are ALFRED's type
// strings ("SinkBasin", "AppleSliced"); class matching is exact.
#ifndef EMBERT_SIM_OBJECT_CLASS_H_
#define EMBERT_SIM_OBJECT_CLASS_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace embert::sim {

// Property bits of a class.
enum ClassFlag : uint32_t {
  kPickupable = 1u << 0,
  kReceptacle = 1u << 1,
  kMovableReceptacle = 1u << 2,  // a pickupable receptacle (Bowl, Pan, ...)
  kOpenable = 1u << 3,
  kToggleable = 1u << 4,
  kSliceable = 1u << 5,
  kHeatable = 1u << 6,
  kCoolable = 1u << 7,
  kCleanable = 1u << 8,
  kSlicingTool = 1u << 9,   // Knife, ButterKnife: needed in hand to slice
  kLightSource = 1u << 10,  // DeskLamp, FloorLamp: the light of look_at_obj_in_light
  kSlice = 1u << 11,        // the pieces a slice action creates (AppleSliced, ...)
  kStructure = 1u << 12,    // walls, windows and fixtures with no interaction
};

// clang-format off
// X(name, flags, width x, height y, depth z in metres): typical axis-aligned
// extents of one instance, used for footprints, visibility and rendering.
#define EMBERT_SIM_OBJECT_CLASSES(X)                                                   \
  X(AlarmClock, kPickupable, 0.15f, 0.10f, 0.08f)                                      \
  X(Apple, kPickupable | kSliceable | kHeatable | kCoolable | kCleanable, 0.09f, 0.09f, \
    0.09f)                                                                             \
  X(AppleSliced, kPickupable | kSlice | kHeatable | kCoolable | kCleanable, 0.09f,     \
    0.09f, 0.02f)                                                                      \
  X(ArmChair, kReceptacle, 0.90f, 0.90f, 0.90f)                                        \
  X(BaseballBat, kPickupable, 0.07f, 0.07f, 0.85f)                                     \
  X(BasketBall, kPickupable, 0.24f, 0.24f, 0.24f)                                      \
  X(Bathtub, kStructure, 1.60f, 0.55f, 0.80f)                                          \
  X(BathtubBasin, kReceptacle, 1.40f, 0.40f, 0.65f)                                    \
  X(Bed, kReceptacle, 1.60f, 0.60f, 2.10f)                                             \
  X(Blinds, kStructure, 1.00f, 1.20f, 0.05f)                                           \
  X(Book, kPickupable | kOpenable, 0.17f, 0.04f, 0.24f)                                \
  X(Boots, kPickupable, 0.15f, 0.30f, 0.30f)                                           \
  X(Bowl, kPickupable | kReceptacle | kMovableReceptacle | kCoolable | kCleanable,     \
    0.18f, 0.08f, 0.18f)                                                               \
  X(Box, kPickupable | kReceptacle | kMovableReceptacle | kOpenable, 0.40f, 0.30f,    \
    0.40f)                                                                             \
  X(Bread, kPickupable | kSliceable | kHeatable | kCoolable, 0.12f, 0.12f, 0.30f)     \
  X(BreadSliced, kPickupable | kSlice | kHeatable | kCoolable, 0.12f, 0.12f, 0.02f)   \
  X(ButterKnife, kPickupable | kSlicingTool | kCleanable, 0.02f, 0.02f, 0.22f)        \
  X(CD, kPickupable, 0.12f, 0.01f, 0.12f)                                              \
  X(Cabinet, kReceptacle | kOpenable, 0.50f, 0.70f, 0.50f)                             \
  X(Candle, kPickupable, 0.08f, 0.15f, 0.08f)                                          \
  X(Cart, kReceptacle, 0.60f, 0.90f, 0.45f)                                            \
  X(CellPhone, kPickupable, 0.07f, 0.01f, 0.14f)                                       \
  X(Chair, kStructure, 0.50f, 0.90f, 0.50f)                                            \
  X(Cloth, kPickupable | kCleanable, 0.30f, 0.02f, 0.30f)                              \
  X(CoffeeMachine, kReceptacle | kToggleable, 0.30f, 0.40f, 0.30f)                     \
  X(CoffeeTable, kReceptacle, 1.10f, 0.45f, 0.60f)                                     \
  X(CounterTop, kReceptacle, 1.60f, 0.06f, 0.65f)                                      \
  X(CreditCard, kPickupable, 0.09f, 0.01f, 0.06f)                                      \
  X(Cup, kPickupable | kReceptacle | kMovableReceptacle | kHeatable | kCoolable |      \
             kCleanable,                                                               \
    0.08f, 0.11f, 0.08f)                                                               \
  X(Curtains, kStructure, 1.40f, 2.00f, 0.10f)                                         \
  X(Desk, kReceptacle, 1.30f, 0.75f, 0.65f)                                            \
  X(DeskLamp, kToggleable | kLightSource, 0.25f, 0.45f, 0.25f)                         \
  X(DiningTable, kReceptacle, 1.50f, 0.75f, 0.90f)                                     \
  X(DishSponge, kPickupable | kCleanable, 0.10f, 0.04f, 0.07f)                         \
  X(Drawer, kReceptacle | kOpenable, 0.50f, 0.15f, 0.45f)                              \
  X(Dresser, kReceptacle, 1.20f, 0.90f, 0.50f)                                         \
  X(Egg, kPickupable | kHeatable | kCoolable | kCleanable, 0.05f, 0.06f, 0.05f)          \
  X(Faucet, kToggleable, 0.10f, 0.25f, 0.20f)                                          \
  X(FloorLamp, kToggleable | kLightSource, 0.40f, 1.70f, 0.40f)                        \
  X(Footstool, kStructure, 0.40f, 0.40f, 0.40f)                                        \
  X(Fork, kPickupable | kCleanable, 0.03f, 0.02f, 0.19f)                               \
  X(Fridge, kReceptacle | kOpenable, 0.80f, 1.80f, 0.75f)                              \
  X(GarbageCan, kReceptacle, 0.35f, 0.45f, 0.35f)                                      \
  X(Glassbottle, kPickupable, 0.08f, 0.30f, 0.08f)                                     \
  X(HandTowel, kPickupable, 0.30f, 0.40f, 0.05f)                                       \
  X(HandTowelHolder, kReceptacle, 0.35f, 0.10f, 0.10f)                                 \
  X(HousePlant, kStructure, 0.35f, 0.60f, 0.35f)                                       \
  X(Kettle, kPickupable | kCleanable, 0.22f, 0.25f, 0.18f)                             \
  X(KeyChain, kPickupable, 0.06f, 0.02f, 0.08f)                                        \
  X(Knife, kPickupable | kSlicingTool | kCleanable, 0.03f, 0.02f, 0.30f)              \
  X(Ladle, kPickupable | kCleanable, 0.09f, 0.06f, 0.32f)                              \
  X(Lamp, kStructure, 0.30f, 0.50f, 0.30f)                                             \
  X(Laptop, kPickupable | kOpenable | kToggleable, 0.35f, 0.03f, 0.25f)                \
  X(LaundryHamper, kReceptacle, 0.50f, 0.60f, 0.40f)                                   \
  X(LaundryHamperLid, kStructure, 0.50f, 0.05f, 0.40f)                                 \
  X(Lettuce, kPickupable | kSliceable | kCoolable | kCleanable, 0.16f, 0.16f, 0.20f)  \
  X(LettuceSliced, kPickupable | kSlice | kCoolable | kCleanable, 0.16f, 0.16f, 0.03f) \
  X(LightSwitch, kToggleable, 0.10f, 0.12f, 0.03f)                                     \
  X(Microwave, kReceptacle | kOpenable | kToggleable, 0.50f, 0.30f, 0.40f)             \
  X(Mirror, kStructure, 0.80f, 1.00f, 0.03f)                                           \
  X(Mug, kPickupable | kReceptacle | kMovableReceptacle | kHeatable | kCoolable |      \
             kCleanable,                                                               \
    0.10f, 0.10f, 0.08f)                                                               \
  X(Newspaper, kPickupable, 0.30f, 0.02f, 0.40f)                                       \
  X(Ottoman, kReceptacle, 0.70f, 0.45f, 0.70f)                                         \
  X(Painting, kStructure, 0.80f, 0.60f, 0.04f)                                         \
  X(Pan, kPickupable | kReceptacle | kMovableReceptacle | kCoolable | kCleanable,      \
    0.30f, 0.06f, 0.45f)                                                               \
  X(PaperTowelRoll, kPickupable, 0.12f, 0.25f, 0.12f)                                  \
  X(Pen, kPickupable, 0.015f, 0.015f, 0.14f)                                           \
  X(Pencil, kPickupable, 0.01f, 0.01f, 0.18f)                                          \
  X(PepperShaker, kPickupable, 0.05f, 0.10f, 0.05f)                                    \
  X(Pillow, kPickupable, 0.55f, 0.15f, 0.40f)                                          \
  X(Plate, kPickupable | kReceptacle | kMovableReceptacle | kHeatable | kCoolable |    \
               kCleanable,                                                             \
    0.25f, 0.03f, 0.25f)                                                               \
  X(Plunger, kPickupable, 0.12f, 0.45f, 0.12f)                                         \
  X(Poster, kStructure, 0.60f, 0.80f, 0.02f)                                           \
  X(Pot, kPickupable | kReceptacle | kMovableReceptacle | kCoolable | kCleanable,      \
    0.30f, 0.18f, 0.25f)                                                               \
  X(Potato, kPickupable | kSliceable | kHeatable | kCoolable | kCleanable, 0.10f,      \
    0.07f, 0.07f)                                                                      \
  X(PotatoSliced, kPickupable | kSlice | kHeatable | kCoolable | kCleanable, 0.07f,    \
    0.07f, 0.02f)                                                                      \
  X(RemoteControl, kPickupable, 0.05f, 0.02f, 0.17f)                                   \
  X(Safe, kReceptacle | kOpenable, 0.45f, 0.45f, 0.45f)                                \
  X(SaltShaker, kPickupable, 0.05f, 0.10f, 0.05f)                                      \
  X(ScrubBrush, kPickupable, 0.12f, 0.40f, 0.12f)                                      \
  X(Shelf, kReceptacle, 0.80f, 0.05f, 0.35f)                                           \
  X(ShowerCurtain, kStructure, 1.40f, 1.90f, 0.05f)                                    \
  X(ShowerDoor, kStructure, 1.00f, 1.90f, 0.05f)                                       \
  X(ShowerGlass, kStructure, 1.00f, 1.90f, 0.05f)                                      \
  X(ShowerHead, kStructure, 0.15f, 0.15f, 0.25f)                                       \
  X(SideTable, kReceptacle, 0.55f, 0.65f, 0.55f)                                       \
  X(Sink, kStructure, 0.70f, 0.20f, 0.55f)                                             \
  X(SinkBasin, kReceptacle, 0.50f, 0.20f, 0.40f)                                       \
  X(SoapBar, kPickupable | kCleanable, 0.09f, 0.03f, 0.06f)                            \
  X(SoapBottle, kPickupable, 0.08f, 0.20f, 0.08f)                                      \
  X(Sofa, kReceptacle, 2.00f, 0.85f, 0.90f)                                            \
  X(Spatula, kPickupable | kCleanable, 0.08f, 0.03f, 0.33f)                            \
  X(Spoon, kPickupable | kCleanable, 0.04f, 0.02f, 0.18f)                              \
  X(SprayBottle, kPickupable, 0.09f, 0.25f, 0.07f)                                     \
  X(Statue, kPickupable, 0.12f, 0.25f, 0.12f)                                          \
  X(StoveBurner, kReceptacle, 0.25f, 0.02f, 0.25f)                                     \
  X(StoveKnob, kToggleable, 0.05f, 0.05f, 0.03f)                                       \
  X(TVStand, kReceptacle, 1.40f, 0.55f, 0.45f)                                         \
  X(TeddyBear, kPickupable, 0.30f, 0.35f, 0.25f)                                       \
  X(Television, kToggleable, 1.10f, 0.65f, 0.10f)                                      \
  X(TennisRacket, kPickupable, 0.30f, 0.04f, 0.68f)                                    \
  X(TissueBox, kPickupable, 0.24f, 0.10f, 0.12f)                                       \
  X(Toaster, kReceptacle | kToggleable, 0.28f, 0.20f, 0.18f)                           \
  X(Toilet, kReceptacle, 0.45f, 0.75f, 0.70f)                                          \
  X(ToiletPaper, kPickupable, 0.11f, 0.11f, 0.11f)                                     \
  X(ToiletPaperHanger, kReceptacle, 0.18f, 0.08f, 0.10f)                               \
  X(Tomato, kPickupable | kSliceable | kHeatable | kCoolable | kCleanable, 0.09f,      \
    0.08f, 0.09f)                                                                      \
  X(TomatoSliced, kPickupable | kSlice | kHeatable | kCoolable | kCleanable, 0.09f,    \
    0.09f, 0.02f)                                                                      \
  X(Towel, kPickupable, 0.45f, 0.60f, 0.05f)                                           \
  X(TowelHolder, kReceptacle, 0.55f, 0.08f, 0.10f)                                     \
  X(Vase, kPickupable, 0.14f, 0.28f, 0.14f)                                            \
  X(Watch, kPickupable, 0.05f, 0.02f, 0.06f)                                           \
  X(WateringCan, kPickupable, 0.30f, 0.25f, 0.15f)                                     \
  X(Window, kStructure, 1.20f, 1.20f, 0.05f)                                           \
  X(WineBottle, kPickupable | kCoolable, 0.08f, 0.32f, 0.08f)
// clang-format on

// The classes; kNone (0) means "no class" and is never a valid object's class.
enum class ObjectClass : uint8_t {
  kNone = 0,
#define EMBERT_SIM_CLASS_ENUM(name, flags, w, h, d) k##name,
  EMBERT_SIM_OBJECT_CLASSES(EMBERT_SIM_CLASS_ENUM)
#undef EMBERT_SIM_CLASS_ENUM
      kCount
};

inline constexpr int kNumObjectClasses = static_cast<int>(ObjectClass::kCount);

// Fixed properties of one class.
struct ObjectClassInfo {
  const char* name;  // ALFRED's type string
  uint32_t flags;    // ClassFlag bits
  float extents[3];  // full size along x (width), y (height), z (depth), metres
};

// The entry for `c`; kNone and out-of-range values give a nameless, flagless entry.
const ObjectClassInfo& ClassInfo(ObjectClass c);

// ALFRED's type string of `c` ("" for kNone).
const char* ClassName(ObjectClass c);

// True if class `c` has every bit of `flags`.
bool HasFlags(ObjectClass c, uint32_t flags);

// The class named exactly `name` (case-sensitive, ALFRED spelling); NotFound otherwise.
absl::StatusOr<ObjectClass> ClassFromName(absl::string_view name);

// True if an object of class `object` may be put into or onto a receptacle of
// class `receptacle` (ALFRED's receptacle rules, widened to every pairing the
// ALFRED expert uses). False when `receptacle` is not a receptacle class.
bool CanContain(ObjectClass receptacle, ObjectClass object);

// The class of the pieces that slicing `whole` makes (AppleSliced for Apple);
// kNone if `whole` is not sliceable.
ObjectClass SliceClassOf(ObjectClass whole);

// How many pieces slicing one object of class `whole` makes (0 if not sliceable).
int SliceCount(ObjectClass whole);

}  // namespace embert::sim

#endif  // EMBERT_SIM_OBJECT_CLASS_H_
