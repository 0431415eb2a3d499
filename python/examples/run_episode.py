"""One episode between embertd and embert-sim, the model choosing every action (or, with
--expert, the simulator's expert), as `embert run` drives it. Addresses: --server/--sim, else
$EMBERT_SERVER/$EMBERT_SIM, else the daemons' defaults."""
import argparse

from embert_client import AgentClient, SimulatorClient, run_episode


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("task", help="<split>/<task>/<trial> or generated/<split>/<seed>")
    parser.add_argument("--server", default=None, help="embertd address")
    parser.add_argument("--sim", default=None, help="embert-sim address")
    parser.add_argument("--policy", default="", help="embert, guided or network (default: the server's)")
    parser.add_argument("--max-steps", type=int, default=0, help="0: the simulator's 1000")
    parser.add_argument("--expert", action="store_true", help="the simulator's expert instead of the model")
    args = parser.parse_args()

    def show(rec):
        target = f" {rec.target}" if rec.target else ""
        outcome = "ok" if rec.success else rec.failure
        print(f"{rec.step:3d} [{rec.instruction_index}] {rec.action}{target} {outcome}")

    with SimulatorClient(args.sim) as sim, AgentClient(args.server) as agent:
        result = run_episode(sim, None if args.expert else agent, args.task, policy=args.policy,
                             max_steps=args.max_steps, on_step=show)
    print(f"goal: {result.goal}\nresult: {'success' if result.success else 'failure'}  "
          f"goal conditions {result.goal_conditions_met}/{result.goal_conditions_total}  "
          f"steps {result.steps} (expert {result.expert_steps})  end {result.end_reason}")


if __name__ == "__main__":
    main()
