// Pickupable objects and the agent start of procedural scenes.
#include <algorithm>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "embert/sim/procgen/scene_generator.h"
#include "geometry.h"

namespace embert::sim::procgen {
namespace {

using C = ObjectClass;

// where objects may go on or in one receptacle
struct Surface {
  int index;       // into spec.objects
  Rect area;       // free area, metres
  double y_floor;  // y of the supporting plane
  std::vector<Rect> taken;
};

std::vector<Surface> Surfaces(const SceneSpec& spec) {
  std::vector<Surface> out;
  for (size_t i = 0; i < spec.objects.size(); ++i) {
    const ObjectSpec& r = spec.objects[i];
    if (!IsSpawnReceptacle(r.cls) || HasFlags(r.cls, kPickupable)) continue;
    Surface s;
    s.index = static_cast<int>(i);
    Rect a = FootprintOf(r);
    a = {a.x0 + 0.02, a.z0 + 0.02, a.x1 - 0.02, a.z1 - 0.02};
    s.area = a;
    // inside if it closes, on top otherwise (the World's Put does the same)
    s.y_floor =
        HasFlags(r.cls, kOpenable) ? r.center.y - r.extents.y / 2 + 0.01 : r.center.y + r.extents.y / 2;
    // fixtures standing on it (appliances, lamps, burners) are not free area
    for (const ObjectSpec& f : spec.objects) {
      if (f.parent_id == r.id) {
        Rect fr = FootprintOf(f);
        s.taken.push_back({fr.x0 - 0.03, fr.z0 - 0.03, fr.x1 + 0.03, fr.z1 + 0.03});
      }
    }
    out.push_back(std::move(s));
  }
  return out;
}

// a free spot for `cls` on surface s, or false
bool Place(ObjectClass cls, Surface* s, Rng* rng, Vec3* at) {
  const Vec3 e = ClassExtents(cls);
  const double w = s->area.x1 - s->area.x0, d = s->area.z1 - s->area.z0;
  if (e.x > w || e.z > d) return false;
  for (int attempt = 0; attempt < 12; ++attempt) {
    const double x = Mm(rng->Real(s->area.x0 + e.x / 2, s->area.x1 - e.x / 2));
    const double z = Mm(rng->Real(s->area.z0 + e.z / 2, s->area.z1 - e.z / 2));
    const Rect r{x - e.x / 2, z - e.z / 2, x + e.x / 2, z + e.z / 2};
    bool clear = true;
    for (const Rect& t : s->taken) clear &= !t.Overlaps(r);
    if (!clear) continue;
    s->taken.push_back({r.x0 - 0.02, r.z0 - 0.02, r.x1 + 0.02, r.z1 + 0.02});
    *at = {x, Mm(s->y_floor + e.y / 2), z};
    return true;
  }
  return false;
}

bool Contains(const std::vector<ObjectClass>& v, ObjectClass c) {
  return std::find(v.begin(), v.end(), c) != v.end();
}

// places one object of class `cls`; false if no receptacle takes it
bool Spawn(ObjectClass cls, const std::vector<ObjectClass>& avoid, bool dirty, std::vector<Surface>* surfaces,
           Rng* rng, SceneSpec* spec) {
  std::vector<int> options;
  for (size_t i = 0; i < surfaces->size(); ++i) {
    const ObjectClass rc = spec->objects[static_cast<size_t>((*surfaces)[i].index)].cls;
    if (CanContain(rc, cls) && !Contains(avoid, rc)) options.push_back(static_cast<int>(i));
  }
  rng->Shuffle(&options);
  for (int i : options) {
    Surface& s = (*surfaces)[static_cast<size_t>(i)];
    Vec3 at;
    if (!Place(cls, &s, rng, &at)) continue;
    ObjectSpec o;
    o.cls = cls;
    o.center = at;
    o.extents = ClassExtents(cls);
    o.parent_id = spec->objects[static_cast<size_t>(s.index)].id;
    o.id = MakeObjectId(cls, at, spec->objects);
    o.open = cls == C::kBox && HasFlags(cls, kOpenable);  // boxes stand open so they can take things
    o.dirty = dirty && HasFlags(cls, kCleanable);
    spec->objects.push_back(std::move(o));
    return true;
  }
  return false;
}

}  // namespace

const std::vector<ObjectClass>& PickupableClasses(RoomKind kind) {
  static const PerRoomKind<std::vector<ObjectClass>> kPickupables = {{
      // kitchen
      {C::kApple,          C::kBread,       C::kEgg,        C::kLettuce,      C::kPotato,     C::kTomato,
       C::kKnife,          C::kButterKnife, C::kFork,       C::kSpoon,        C::kSpatula,    C::kLadle,
       C::kBowl,           C::kCup,         C::kMug,        C::kPlate,        C::kPan,        C::kPot,
       C::kKettle,         C::kDishSponge,  C::kSaltShaker, C::kPepperShaker, C::kSoapBottle, C::kWineBottle,
       C::kPaperTowelRoll, C::kCellPhone,   C::kCreditCard},
      // living room
      {C::kRemoteControl, C::kKeyChain, C::kCreditCard, C::kCellPhone, C::kLaptop, C::kPillow, C::kNewspaper,
       C::kBook, C::kBox, C::kVase, C::kStatue, C::kWatch, C::kWateringCan, C::kTissueBox, C::kBowl,
       C::kPlate, C::kCandle},
      // bedroom
      {C::kAlarmClock,  C::kBook,       C::kCD,           C::kCellPhone, C::kCreditCard,
       C::kKeyChain,    C::kLaptop,     C::kPen,          C::kPencil,    C::kPillow,
       C::kBaseballBat, C::kBasketBall, C::kTennisRacket, C::kTeddyBear, C::kMug,
       C::kBowl,        C::kBox,        C::kWatch,        C::kTissueBox, C::kCloth},
      // bathroom
      {C::kSoapBar, C::kSoapBottle, C::kToiletPaper, C::kTowel, C::kHandTowel, C::kCloth, C::kSprayBottle,
       C::kCandle, C::kPlunger, C::kScrubBrush, C::kTissueBox, C::kDishSponge},
  }};
  return ForRoomKind(kPickupables, kind);
}

bool IsSpawnReceptacle(ObjectClass cls) {
  if (!HasFlags(cls, kReceptacle)) return false;
  return cls != C::kStoveBurner && cls != C::kToaster && cls != C::kCoffeeMachine && cls != C::kSafe;
}

absl::StatusOr<SceneSpec> GenerateScene(const SceneRequest& request) {
  absl::StatusOr<SceneSpec> layout = GenerateLayout(request.layout);
  if (!layout.ok()) return layout.status();
  SceneSpec spec = *std::move(layout);
  Rng rng(MixSeed(request.seed, 0x636f6e74656e74ull));
  std::vector<Surface> surfaces = Surfaces(spec);
  // the required objects first, away from the avoided receptacle classes
  for (ObjectClass cls : request.required) {
    if (!Spawn(cls, request.avoid_parents, Contains(request.dirty, cls), &surfaces, &rng, &spec)) {
      return absl::FailedPreconditionError(
          absl::StrCat("no receptacle of ", spec.name, " takes a ", ClassName(cls)));
    }
  }
  const std::vector<ObjectClass>& pool = PickupableClasses(request.layout.kind);
  const int n = request.layout.kind == RoomKind::kKitchen ? rng.Int(12, 20) : rng.Int(8, 15);
  for (int i = 0; i < n; ++i) {
    const ObjectClass cls = rng.Pick(pool);
    Spawn(cls, {}, Contains(request.dirty, cls) || rng.Chance(0.15), &surfaces, &rng, &spec);
  }
  // appliances start off and closed; the television and the toilet lid vary
  for (ObjectSpec& o : spec.objects) {
    if (o.cls == C::kTelevision) o.toggled = rng.Chance(0.3);
    if (o.cls == C::kToilet && HasFlags(o.cls, kOpenable)) o.open = rng.Chance(0.5);
  }
  spec.agent = {rng.Pick(spec.reachable), 90 * rng.Int(0, 3), 30};
  return spec;
}

}  // namespace embert::sim::procgen
