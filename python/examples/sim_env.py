"""SimEnv, the Gym-style loop: a simple agent of your own drives embert-sim. This one walks
ahead, turns when blocked, and picks up the largest front-view object whenever there is one.
Address: --sim, else $EMBERT_SIM, else 127.0.0.1:50061."""
import argparse

from embert_client import SimEnv


def choose(obs, last_info):
    """The agent: (action, object)."""
    if obs.panorama.views[0].detections and not obs.agent.held_object_id:
        return "PickupObject", 0  # detections come largest first
    if last_info is not None and not last_info["success"]:
        return "RotateRight", None
    return "MoveAhead", None


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("task", help="<split>/<task>/<trial> or generated/<split>/<seed>")
    parser.add_argument("--sim", default=None, help="embert-sim address (host:port or unix:/path)")
    parser.add_argument("--max-steps", type=int, default=50)
    args = parser.parse_args()
    with SimEnv(args.sim, max_steps=args.max_steps) as env:
        obs = env.reset(args.task)
        print(f"goal: {env.goal}")
        done, info, total = False, None, 0.0
        while not done:
            action, target = choose(obs, info)
            obs, reward, done, info = env.step(action, target)
            total += reward
            print(f"{obs.step:3d} {action:12s} {'ok' if info['success'] else info['failure_reason']}"
                  f" reward {reward:+.2f}")
        print(f"return {total:.2f}, goal conditions {info['goal_conditions_met']}/"
              f"{info['goal_conditions_total']}, success {info['metrics'].success}")


if __name__ == "__main__":
    main()
