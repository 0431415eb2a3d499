"""Actions by name, and the interactions that need a target."""
from ._proto.embert.v1 import common_pb2

_PREFIX = "ACTION_"


def _alfred_name(enum_name):
    # ACTION_PICKUP_OBJECT -> PickupObject
    return "".join(w.capitalize() for w in enum_name[len(_PREFIX):].split("_"))


# ALFRED's names in the wire enum's order: MoveAhead, RotateLeft, ..., Stop
ACTION_NAMES = {_alfred_name(v.name): v.number for v in common_pb2.Action.DESCRIPTOR.values
                if v.number != common_pb2.ACTION_UNSPECIFIED}
INTERACTIONS = frozenset(range(common_pb2.ACTION_PICKUP_OBJECT, common_pb2.ACTION_SLICE_OBJECT + 1))


def action_name(action):
    """"PickupObject" for common_pb2.ACTION_PICKUP_OBJECT; "Unspecified" for 0; "Action_99" for a
    number the enum does not have."""
    try:
        return _alfred_name(common_pb2.Action.Name(action))
    except ValueError:
        return f"Action_{action}"


def parse_action(action, field="action"):
    """An Action number from ALFRED's name ("MoveAhead"), the enum's name ("ACTION_MOVE_AHEAD")
    or the number; ValueError naming `field` and the accepted names otherwise."""
    if isinstance(action, bool):
        pass
    elif isinstance(action, int):
        if action in ACTION_NAMES.values():
            return action
    elif isinstance(action, str):
        if action in ACTION_NAMES:
            return ACTION_NAMES[action]
        if action.startswith(_PREFIX) and _alfred_name(action) in ACTION_NAMES:
            return ACTION_NAMES[_alfred_name(action)]
    raise ValueError(f"{field} = {action!r} is not an action: one of {', '.join(ACTION_NAMES)} "
                     f"(or its ACTION_ enum name or number 1..{len(ACTION_NAMES)})")


def is_interaction(action):
    return action in INTERACTIONS


def failure_reason_name(reason):
    """The simulator's snake_case name of a FailureReason ("hand_empty"; "" for unspecified)."""
    if reason == common_pb2.FAILURE_REASON_UNSPECIFIED:
        return ""
    try:
        return common_pb2.FailureReason.Name(reason)[len("FAILURE_REASON_"):].lower()
    except ValueError:
        return f"reason_{reason}"
