"""The .deb as a user gets it: packed from the build folder by cpack (nothing is rebuilt), its
control fields, conffiles and contents; unpacked into a scratch root with `dpkg -x`, where the
installed programs find every library, `embertd --version` runs, and the installed embertd and
embert-sim, started with the installed configs (their paths moved into the scratch root, TCP
ports set to 0), answer the installed `embert health` and host a short episode."""
import json
import os
import subprocess
import sys
import unittest

import deploy_util as du

EXPECTED_FILES = [
    "usr/bin/embertd", "usr/bin/embert-sim", "usr/bin/embert",
    "usr/share/embert/models/embert-small/config.json",
    "usr/share/embert/models/embert-small/model.safetensors",
    "usr/share/embert/models/embert-small/vocab.txt",
    "usr/share/embert/assets/manifest.txt",
    "usr/lib/systemd/system/embertd.service", "usr/lib/systemd/system/embert-sim.service",
    "usr/lib/sysusers.d/embert.conf",
    "etc/embert/embertd.json", "etc/embert/embert-sim.json",
    "usr/share/doc/embert/operations.md", "usr/share/doc/embert/README.md",
]


class PackageTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = du.scratch_dir("embert_package_")
        cls.deb, cls.pack_s = du.pack(os.path.join(cls.tmp, "pack"))
        print(f"cpack: {cls.pack_s:.1f} s, {os.path.getsize(cls.deb) / 1e6:.1f} MB", file=sys.stderr)
        cls.root = os.path.join(cls.tmp, "root")
        subprocess.run(["dpkg-deb", "-x", cls.deb, cls.root], check=True)

    @classmethod
    def tearDownClass(cls):
        du.remove(cls.tmp)

    def field(self, name):
        return subprocess.run(["dpkg-deb", "-f", self.deb, name], capture_output=True, text=True,
                              check=True).stdout.strip()

    def test_control_fields_name_the_package_and_its_libraries(self):
        version = du.package_version()
        self.assertEqual(os.path.basename(self.deb), f"embert_{version}_amd64.deb")
        self.assertEqual(self.field("Package"), "embert")
        self.assertEqual(self.field("Version"), version)
        depends = [d.strip().split(" ")[0] for d in self.field("Depends").split(",")]
        # dpkg-shlibdeps found the linked libraries; Mesa's driver is named by hand
        for lib in ("libc6", "libgrpc++1.51", "libprotobuf32", "libopencv-core406",
                    "libegl-mesa0", "libgl1-mesa-dri", "passwd"):
            self.assertIn(lib, depends)

    def test_conffiles_and_maintainer_scripts(self):
        control = os.path.join(self.tmp, "control")
        subprocess.run(["dpkg-deb", "-e", self.deb, control], check=True)
        with open(os.path.join(control, "conffiles")) as f:
            self.assertEqual(f.read().split(), ["/etc/embert/embertd.json", "/etc/embert/embert-sim.json"])
        for script in ("postinst", "postrm"):
            self.assertTrue(os.access(os.path.join(control, script), os.X_OK), script)
            subprocess.run(["sh", "-n", os.path.join(control, script)], check=True)

    def test_contents_are_the_install_layout(self):
        for path in EXPECTED_FILES:
            self.assertTrue(os.path.isfile(os.path.join(self.root, path)), path)
        listing = subprocess.run(["dpkg-deb", "-c", self.deb], capture_output=True, text=True,
                                 check=True).stdout
        # nothing from the build tree or the tests
        self.assertNotIn("gtest", listing)
        self.assertNotIn("/usr/local", listing)
        self.assertNotIn("_test", listing)

    def test_installed_programs_find_their_libraries_and_run(self):
        for prog in ("embertd", "embert-sim", "embert"):
            path = os.path.join(self.root, "usr", "bin", prog)
            ldd = subprocess.run(["ldd", path], capture_output=True, text=True, check=True).stdout
            self.assertNotIn("not found", ldd, prog)
            out = subprocess.run([path, "--version"], capture_output=True, text=True)
            self.assertEqual(out.returncode, 0, out.stderr)
            self.assertEqual(out.stdout.strip(), f"{prog} {du.package_version()}")

    def test_installed_daemons_serve_with_the_installed_configs(self):
        du.make_runtime_dirs(self.root)
        sim_config, _, sim_moved = du.relocated_config(self.root, "embert-sim")
        agent_config, original, agent_moved = du.relocated_config(self.root, "embertd")
        # the configs name what the package installs
        self.assertTrue(os.path.isfile(os.path.join(agent_moved["model_dir"], "config.json")))
        self.assertTrue(os.path.isfile(os.path.join(sim_moved["asset_dir"], "manifest.txt")))
        logs = os.path.join(self.tmp, "logs")
        os.makedirs(logs, exist_ok=True)
        procs = [du.start_installed(self.root, "embertd", agent_config, logs),
                 du.start_installed(self.root, "embert-sim", sim_config, logs)]
        try:
            self.check_health_and_an_episode(original)
        finally:
            codes = [du.stop(p) for p, _ in procs]
            for _, log in procs:
                log.seek(0)
                print(log.read()[-2000:], file=sys.stderr)
                log.close()
        self.assertEqual(codes, [0, 0])

    def check_health_and_an_episode(self, original):
        embert = os.path.join(self.root, "usr", "bin", "embert")
        server = "unix:" + self.root + "/run/embert/embertd.sock"
        sim = "unix:" + self.root + "/run/embert/embert-sim.sock"
        health = subprocess.run([embert, "health", "--server", server, "--sim", sim, "--json", "-"],
                                capture_output=True, text=True, timeout=60)
        self.assertEqual(health.returncode, 0, health.stdout + health.stderr)
        status = json.loads(health.stdout)
        self.assertEqual(status["embertd"]["status"], "SERVING")
        self.assertEqual(status["embert-sim"]["status"], "SERVING")
        info = json.loads(subprocess.run([embert, "info", "--server", server, "--json", "-"],
                                         capture_output=True, text=True, check=True).stdout)
        self.assertEqual(info["model_dir"], self.root + original["model_dir"])
        run = subprocess.run([embert, "run", "--task", "generated/valid_seen/3", "--server", server,
                              "--sim", sim, "--max-steps", "4", "--json", "-"],
                             capture_output=True, text=True, timeout=180)
        self.assertEqual(run.returncode, 0, run.stderr)
        episode = json.loads(run.stdout)
        self.assertEqual(episode["steps"], 4)
        self.assertEqual(len(episode["trajectory"]), 4)


if __name__ == "__main__":
    unittest.main()
