"""embert-sim alone: the simulator's expert plays a task through masks, as an agent would.
Address: --sim, else $EMBERT_SIM, else 127.0.0.1:50061."""
import argparse

from embert_client import SimulatorClient, action_name
from embert_client.actions import is_interaction


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("task", nargs="?", help="<split>/<task>/<trial> or generated/<split>/<seed>; "
                        "default: the first task of valid_seen")
    parser.add_argument("--sim", default=None, help="embert-sim address (host:port or unix:/path)")
    args = parser.parse_args()
    with SimulatorClient(args.sim) as sim:
        sim.wait_ready()
        task = args.task or sim.list_tasks("valid_seen", limit=1).tasks[0].ref.alfred
        episode = sim.create_episode(task)
        print(f"{task}\ngoal: {episode.goal} (expert: {episode.expert_steps} steps)")
        try:
            while True:
                expert = sim.expert_action(episode.episode_id)
                mask = expert.mask if is_interaction(expert.action) else None
                out = sim.act(episode.episode_id, expert.action, mask=mask)
                target = f" {out.target_object_id}" if out.target_object_id else ""
                print(f"{out.observation.step:3d} {action_name(expert.action)}{target} "
                      f"{'ok' if out.result.success else out.result.error_message}")
                if out.done:
                    break
        finally:
            sim.close_episode(episode.episode_id)
        m = out.metrics
        print(f"success {m.success}, goal conditions {m.goal_conditions_met}/{m.goal_conditions_total}")


if __name__ == "__main__":
    main()
