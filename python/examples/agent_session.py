"""embertd alone: the model and the server's limits, one session stepped on an empty panorama,
and the server's counters. Address: --server, else $EMBERT_SERVER, else 127.0.0.1:50051."""
import argparse

from embert_client import AgentClient, common_pb2


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--server", default=None, help="embertd address (host:port or unix:/path)")
    parser.add_argument("--steps", type=int, default=3)
    args = parser.parse_args()
    with AgentClient(args.server) as agent:
        agent.wait_ready()
        info = agent.model_info()
        print(f"{agent.address}: {agent.health()}, model {info.model_dir} "
              f"({info.parameter_count} parameters, default policy {info.default_policy})")
        # four views, no detections: the model can still navigate
        panorama = common_pb2.Panorama(views=[common_pb2.PanoramaView() for _ in range(4)])
        with agent.create_session("Put a washed apple in the fridge.",
                                  ["Walk to the sink.", "Wash the apple.", "Open the fridge."]) as session:
            for _ in range(args.steps):
                out = session.step(panorama)
                print(f"step {out.step}: {out.action_name} (instruction {out.instruction_index}: "
                      f"{out.instruction!r}) in {out.timing.server_ms:.2f} ms")
        stats = agent.stats()
        print(f"server: {stats.steps} steps, {stats.sessions_active} sessions open, "
              f"p50 {stats.step_latency.p50_ms:.2f} ms")


if __name__ == "__main__":
    main()
