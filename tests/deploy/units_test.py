"""The install rules and the systemd integration: `cmake --install` into a scratch root
(DESTDIR, nothing rebuilt), with the host's systemd units beside the installed ones;
`systemd-analyze verify --root` passes both units with no output at all (a broken unit in the
same root does not), `systemd-sysusers --root` makes the embert user from the installed entry,
and the units agree with the configs (sockets in the shared /run/embert, state_dir the unit's
StateDirectory, the same hardening on both)."""
import json
import os
import shutil
import subprocess
import sys
import unittest

import deploy_util as du

UNITS = ("embertd.service", "embert-sim.service")
HARDENING = {"NoNewPrivileges": "true", "ProtectSystem": "strict", "ProtectHome": "true",
             "PrivateTmp": "true", "User": "embert", "Group": "embert"}


def unit_settings(path):
    """key -> list of values of a unit file (keys may repeat)."""
    settings = {}
    with open(path) as f:
        for line in f:
            line = line.strip()
            if line and not line.startswith(("#", "[")) and "=" in line:
                key, value = line.split("=", 1)
                settings.setdefault(key, []).append(value)
    return settings


class UnitsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = du.scratch_dir("embert_units_")
        cls.root = os.path.join(cls.tmp, "root")
        subprocess.run(["cmake", "--install", du.BUILD, "--prefix", "/usr"], check=True,
                       capture_output=True, env=dict(os.environ, DESTDIR=cls.root))
        # the units the installed ones name (multi-user.target, network-online.target, ...)
        shutil.copytree("/lib/systemd/system", os.path.join(cls.root, "lib", "systemd", "system"),
                        symlinks=True)
        cls.unit_dir = os.path.join(cls.root, "usr", "lib", "systemd", "system")

    @classmethod
    def tearDownClass(cls):
        du.remove(cls.tmp)

    def verify(self, *units):
        return subprocess.run(["systemd-analyze", "verify", "--man=no", f"--root={self.root}", *units],
                              capture_output=True, text=True)

    def test_both_units_verify_with_no_output(self):
        r = self.verify(*UNITS)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stderr, "")
        self.assertEqual(r.stdout, "")

    def test_verify_catches_a_broken_unit(self):
        broken = os.path.join(self.unit_dir, "embert-broken.service")
        with open(os.path.join(self.unit_dir, "embertd.service")) as f:
            text = f.read().replace("/usr/bin/embertd", "/usr/bin/embertd-absent")
        with open(broken, "w") as f:
            f.write(text + "\n[Service]\nProtectSytem=strict\n")
        try:
            r = self.verify("embert-broken.service")
        finally:
            os.remove(broken)
        self.assertIn("embertd-absent", r.stderr)
        self.assertIn("ProtectSytem", r.stderr)

    def test_sysusers_entry_makes_the_units_user(self):
        r = subprocess.run(["systemd-sysusers", f"--root={self.root}", "embert.conf"], capture_output=True,
                           text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(self.root, "etc", "passwd")) as f:
            users = {line.split(":")[0]: line.strip().split(":") for line in f}
        self.assertIn("embert", users)
        self.assertEqual(users["embert"][5:], ["/var/lib/embert", "/usr/sbin/nologin"])
        self.assertLess(int(users["embert"][2]), 1000)  # a system user
        with open(os.path.join(self.root, "etc", "group")) as f:
            self.assertIn("embert", [line.split(":")[0] for line in f])

    def test_units_and_configs_agree(self):
        for unit, config_name in zip(UNITS, ("embertd", "embert-sim")):
            s = unit_settings(os.path.join(self.unit_dir, unit))
            for key, value in HARDENING.items():
                self.assertEqual(s.get(key), [value], f"{unit} {key}")
            # one shared socket folder that neither unit removes when it stops
            self.assertEqual(s["RuntimeDirectory"], ["embert"], unit)
            self.assertEqual(s["RuntimeDirectoryPreserve"], ["yes"], unit)
            self.assertEqual(s["StateDirectory"], [f"embert/{config_name}"], unit)
            exec_start = s["ExecStart"][0].split()
            self.assertTrue(os.access(self.root + exec_start[0], os.X_OK), exec_start[0])
            config_path = exec_start[exec_start.index("--config") + 1]
            self.assertEqual(config_path, f"/etc/embert/{config_name}.json")
            with open(self.root + config_path) as f:
                config = json.load(f)
            sockets = [a for a in config["listen"] if a.startswith("unix:")]
            self.assertEqual(sockets, [f"unix:/run/embert/{config_name}.sock"], unit)
            self.assertEqual(config["state_dir"], f"/var/lib/embert/{config_name}", unit)
        print(f"units verified in {self.root}", file=sys.stderr)


if __name__ == "__main__":
    if shutil.which("systemd-analyze") is None or shutil.which("systemd-sysusers") is None:
        print("SKIP: systemd-analyze or systemd-sysusers is missing (Debian package systemd)")
        sys.exit(du.SKIP)
    unittest.main()
