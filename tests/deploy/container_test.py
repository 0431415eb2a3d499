"""The container images: scripts/container-build makes the Debian 12 base (mmdebstrap, when it
is missing) and both images from the packed .deb; embertd and embert-sim run in them with
their ports published on the host's loopback, PID 1 is tini and the daemons run as embert;
the images' HEALTHCHECKs pass; the host's `embert` drives an episode (a session in embertd,
an episode in embert-sim) into them; `podman stop` ends each daemon through its SIGTERM
drain with exit 0. The images and containers of the run are removed; the base is kept."""
import json
import os
import shutil
import subprocess
import sys
import time
import unittest

import deploy_util as du

CONF = os.path.join(du.ROOT, "deploy", "containers.conf")
ENV = dict(os.environ, CONTAINERS_CONF=os.environ.get("CONTAINERS_CONF", CONF))
TAG = f"test-{os.getpid()}"
BASE = "localhost/embert-debian:12"  # scripts/container-build's base image
EMBERT = os.path.join(du.BUILD, "bin", "embert")


def podman(*args, check=True, timeout=120):
    r = subprocess.run(["podman", *args], capture_output=True, text=True, env=ENV, timeout=timeout)
    if check and r.returncode != 0:
        raise RuntimeError(f"podman {' '.join(args)}: {r.stderr}")
    return r.stdout.strip()


def run_container(image, port, names):
    """Starts `image` detached with `port` published on a free loopback port (its name appended
    to `names` first, for the clean-up); (name, address)."""
    name = f"{image.split('/')[1].replace(':', '-')}"
    names.append(name)
    podman("run", "--detach", "--name", name, "--publish", f"127.0.0.1::{port}", image)
    host_port = podman("port", name, str(port)).rsplit(":", 1)[1]
    return name, f"127.0.0.1:{host_port}"


def wait_healthy(server, sim, seconds=90):
    deadline = time.monotonic() + seconds
    while True:
        r = subprocess.run([EMBERT, "health", "--server", server, "--sim", sim, "--connect-timeout-s", "2"],
                           capture_output=True, text=True)
        if r.returncode == 0 or time.monotonic() > deadline:
            return r
        time.sleep(0.5)


class ContainerTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        t0 = time.monotonic()
        had_base = subprocess.run(["podman", "image", "exists", BASE], env=ENV).returncode == 0
        r = subprocess.run([os.path.join(du.ROOT, "scripts", "container-build"), "--tag", TAG],
                           capture_output=True, text=True, env=dict(ENV, EMBERT_BUILD_DIR=du.BUILD))
        cls.build_s = time.monotonic() - t0
        print(r.stderr, file=sys.stderr)
        print(f"container-build: {cls.build_s:.0f} s (base image {'reused' if had_base else 'made'})",
              file=sys.stderr)
        if r.returncode != 0:
            raise RuntimeError(f"container-build failed:\n{r.stdout}\n{r.stderr}")
        cls.images = r.stdout.split()
        cls.names = []

    @classmethod
    def tearDownClass(cls):
        for name in cls.names:
            podman("rm", "--force", name, check=False)
        for image in getattr(cls, "images", []):
            podman("rmi", "--force", image, check=False)

    def test_images_run_both_daemons_for_an_episode_from_the_host(self):
        self.assertEqual(self.images, [f"localhost/embertd:{TAG}", f"localhost/embert-sim:{TAG}"])
        agent, server = run_container(self.images[0], 50051, self.names)
        sim_name, sim = run_container(self.images[1], 50061, self.names)
        t0 = time.monotonic()
        health = wait_healthy(server, sim)
        self.assertEqual(health.returncode, 0, health.stdout + health.stderr + podman("logs", agent))
        print(f"both containers serving {time.monotonic() - t0:.1f} s after start", file=sys.stderr)
        for name, daemon in ((agent, "embertd"), (sim_name, "embert-sim")):
            self.check_inside(name, daemon)
        t0 = time.monotonic()
        run = subprocess.run([EMBERT, "run", "--task", "generated/valid_seen/3", "--server", server,
                              "--sim", sim, "--max-steps", "4", "--json", "-"],
                             capture_output=True, text=True, timeout=180)
        self.assertEqual(run.returncode, 0, run.stderr)
        print(f"episode of 4 steps through the containers: {time.monotonic() - t0:.1f} s", file=sys.stderr)
        steps = json.loads(run.stdout)["steps"]
        self.assertEqual(steps, 4)
        stats = json.loads(subprocess.run([EMBERT, "stats", "--server", server, "--json", "-"],
                                          capture_output=True, text=True, check=True).stdout)
        self.assertEqual(int(stats["sessions_created"]), 1)
        self.assertEqual(int(stats["steps"]), steps)
        for name in (agent, sim_name):
            podman("stop", "--time", "30", name)
            self.assertEqual(podman("inspect", "--format", "{{.State.ExitCode}}", name), "0",
                             podman("logs", name))

    def check_inside(self, name, daemon):
        """tini is PID 1, the daemon runs as embert, and the image's HEALTHCHECK passes."""
        self.assertEqual(podman("exec", name, "cat", "/proc/1/comm"), "tini")
        top = podman("top", name, "user", "comm").splitlines()[1:]
        self.assertIn(["embert", daemon[:15]], [line.split() for line in top])
        self.assertNotIn("root", [line.split()[0] for line in top])
        self.assertEqual(subprocess.run(["podman", "healthcheck", "run", name], env=ENV,
                                        capture_output=True, text=True).returncode, 0)


if __name__ == "__main__":
    missing = [t for t in ("podman", "mmdebstrap") if shutil.which(t) is None]
    if missing or os.geteuid() != 0:
        print(f"SKIP: needs root and {' and '.join(missing) or 'podman'} (scripts/setup installs them)")
        sys.exit(du.SKIP)
    unittest.main()
