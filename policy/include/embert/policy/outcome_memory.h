// What a session knows from the outcomes of its own actions.
//
// A policy cannot see the simulator, but it sees every action the session
// returned and, in the next request, whether it succeeded and why not. Some
// failures follow from what the agent itself has done, as ALFRED's simulator
// decides them:
//   - "blocked": the agent moves on a grid, a MoveAhead that succeeds goes
//     exactly one cell along the heading it was taken at, and a refused one
//     leaves the agent in place. Dead reckoning gives the agent's cell
//     relative to where the session started; the simulator refuses a move by
//     its target cell alone, so a cell a MoveAhead was refused into is
//     blocked from every side.
//   - "hand_empty" / "hand_full": a PutObject needs an object in hand and a
//     PickupObject an empty hand. A session starts empty-handed, as every
//     ALFRED episode does; a successful PickupObject fills the hand, a
//     successful PutObject empties it, and those two reasons say how it is.
//     With the tag class of the object an interaction acted on (the
//     model's StepOutput.object_tags; -1 when not known) it also knows what
//     the hand holds, what it put down last and into what, and whether that
//     receptacle was closed after (Hand).
//   - "horizon_limit": the camera tilts within fixed limits; a LookDown
//     refused at horizon h is refused at h and at every horizon that looks
//     further down (a larger camera_horizon_deg), a LookUp likewise upwards.
//     The horizon is the panorama's.
// KnownFailure names the reason an action is known to meet now.
//
// It also counts how often the agent has come to each cell and heading
// (Arrive). A policy that keeps arriving at the same states is in a loop, and
// WearAfter says how worn the way each navigation action opens is, so that
// the loop escape can take the agent where it has been least (docs/api.md,
// "Policies").
#ifndef EMBERT_POLICY_OUTCOME_MEMORY_H_
#define EMBERT_POLICY_OUTCOME_MEMORY_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"

namespace embert::policy {

class OutcomeMemory {
 public:
  // The heading index (0..3) of a yaw in degrees: the nearest multiple of 90,
  // clockwise from the session's own frame; any float, negative included.
  static int HeadingOf(float yaw_deg);

  // The outcome of `action` (a model action name) taken facing `yaw_deg` at
  // camera horizon `horizon_deg`, on an object of tag class `object_tag` (the
  // receptacle for a PutObject; -1: none, or not known); `failure_reason` as
  // in ActionResult.
  void Record(std::string_view action, float yaw_deg, float horizon_deg, bool succeeded,
              std::string_view failure_reason, int object_tag = -1);

  // The failure reason `action` is known to meet if taken now, facing
  // `yaw_deg` at horizon `horizon_deg`: "blocked", "hand_empty", "hand_full",
  // "horizon_limit", or "" when nothing is known against it.
  std::string_view KnownFailure(std::string_view action, float yaw_deg, float horizon_deg) const;

  // The agent stands where the outcomes so far put it, facing `yaw_deg`: an
  // arrival at that cell and heading when either differs from the last
  // call's (the first call is one).
  void Arrive(float yaw_deg);

  // Arrivals at the agent's cell facing `yaw_deg`.
  int ArrivalsHere(float yaw_deg) const;

  // How worn the way a move opens is, compared in this order: whether the
  // agent then faces a cell known blocked, its arrivals so far at the cell and
  // heading the move leads to, and the arrivals (in any heading) at the cell it
  // then faces. Fewer is less worn.
  struct Wear {
    bool faces_blocked = false;
    int arrivals = 0;
    int faced_cell_arrivals = 0;
    auto operator<=>(const Wear&) const = default;
  };
  // The Wear after `action` taken facing `yaw_deg` (RotateLeft and RotateRight
  // as quarter-turns); nullopt for a MoveAhead into a cell known blocked and
  // for any action but MoveAhead, RotateLeft and RotateRight.
  std::optional<Wear> WearAfter(std::string_view action, float yaw_deg) const;

  // What the session knew of its position and hand is lost (a step whose
  // outcome was not reported): starts over at a new origin with no cell known
  // blocked and the hand unknown. The camera's limits stay known.
  void Forget();

  // Whether the agent holds an object; nullopt when that is not known.
  std::optional<bool> holding() const { return holding_; }

  // What the hand did, by tag class (-1: none, or not known). A successful
  // PickupObject sets `held` and clears the rest; a successful PutObject
  // clears `held` and sets `put` and `put_into`.
  struct Hand {
    int held = -1;                 // the object in hand
    int put = -1;                  // the object the last successful PutObject put down
    int put_into = -1;             // the receptacle it went into
    bool put_into_closed = false;  // a CloseObject on that class succeeded after the put
  };
  const Hand& hand() const { return hand_; }

  // The last two successful PutObjects by tag class, newest first; unlike
  // Hand they outlast a PickupObject and Forget, since what was put down
  // stays where it went.
  struct Put {
    int object = -1;  // what was put down
    int into = -1;    // the receptacle it went into
    bool operator==(const Put&) const = default;
  };
  const std::array<Put, 2>& puts() const { return puts_; }

  // Whether the agent stands at the cell, facing the heading of `yaw_deg`,
  // where the last successful PutObject was taken facing the same way: what
  // it put down is then in front of it. False after Forget.
  bool AtLastPut(float yaw_deg) const;

  // Whether a ToggleObjectOn has lit something this session (it succeeded,
  // or was refused as already_on); also kept over Forget.
  bool lit() const { return lit_; }

  int blocked_cells() const { return static_cast<int>(blocked_.size()); }
  size_t bytes() const;

  // The whole memory as bytes, and back: Parse of Serialize's bytes gives a
  // memory that answers every query as this one does. Parse returns false
  // (and leaves *out unspecified) on bytes it did not write.
  std::string Serialize() const;
  static bool Parse(std::string_view bytes, OutcomeMemory* out);

 private:
  struct Cell {
    int32_t x = 0, z = 0;
    bool operator==(const Cell&) const = default;
    template <typename H>
    friend H AbslHashValue(H h, const Cell& c) {
      return H::combine(std::move(h), c.x, c.z);
    }
  };
  struct State {
    Cell cell;
    int heading = 0;
    bool operator==(const State&) const = default;
    template <typename H>
    friend H AbslHashValue(H h, const State& s) {
      return H::combine(std::move(h), s.cell, s.heading);
    }
  };
  static Cell Step(Cell from, int heading);
  static bool Less(const Cell& a, const Cell& b);
  static bool Less(const State& a, const State& b);
  Cell Ahead(float yaw_deg) const { return Step(at_, HeadingOf(yaw_deg)); }

  Cell at_;                            // relative to the session's first cell
  absl::flat_hash_set<Cell> blocked_;  // cells a MoveAhead was refused into
  std::optional<bool> holding_ = false;
  Hand hand_;
  std::array<Put, 2> puts_;
  std::optional<State> put_at_;  // where the last put was taken
  bool lit_ = false;
  std::optional<float> down_refused_at_, up_refused_at_;  // horizons of refused looks
  absl::flat_hash_map<State, int> state_arrivals_;
  absl::flat_hash_map<Cell, int> cell_arrivals_;
  std::optional<State> last_state_;  // where the last Arrive found the agent
};

}  // namespace embert::policy

#endif  // EMBERT_POLICY_OUTCOME_MEMORY_H_
