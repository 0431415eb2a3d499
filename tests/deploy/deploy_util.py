"""Helpers of the deploy tests: the build folder, the packed .deb, the installed configs moved
into a scratch root, and the installed daemons started from it."""
import json
import os
import re
import shutil
import subprocess
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("EMBERT_BINARY_DIR", os.path.join(ROOT, "build"))
SKIP = 77  # ctest SKIP_RETURN_CODE of these tests
DAEMONS = {"embertd": ["embertd"], "embert-sim": ["embert-sim", "serve"]}


def package_version():
    """CPACK_PACKAGE_VERSION of the build folder's CPackConfig.cmake."""
    with open(os.path.join(BUILD, "CPackConfig.cmake")) as f:
        return re.search(r'set\(CPACK_PACKAGE_VERSION "([^"]+)"\)', f.read()).group(1)


def pack(out_dir):
    """Packs the build folder into out_dir with cpack (which packs what is built and builds
    nothing); returns the .deb's path and the seconds it took."""
    t0 = time.monotonic()
    r = subprocess.run(["cpack", "--config", os.path.join(BUILD, "CPackConfig.cmake"), "-B", out_dir],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"cpack failed:\n{r.stdout}\n{r.stderr}")
    debs = [n for n in os.listdir(out_dir) if n.endswith(".deb")]
    if len(debs) != 1:
        raise RuntimeError(f"cpack wrote {debs}, not one .deb")
    return os.path.join(out_dir, debs[0]), time.monotonic() - t0


def relocated_config(root, name, port_zero=True):
    """The installed /etc/embert/<name>.json of `root` with its absolute paths moved into `root`
    (unix:/run/... too) and, with port_zero, every TCP port replaced by 0, so that the daemon
    runs from the scratch root beside others; written to root/etc/embert/<name>.scratch.json."""
    with open(os.path.join(root, "etc", "embert", f"{name}.json")) as f:
        config = json.load(f)

    def move(v):
        if isinstance(v, list):
            return [move(x) for x in v]
        if not isinstance(v, str):
            return v
        if v.startswith("unix:/"):
            return "unix:" + root + v[len("unix:"):]
        if v.startswith("/"):
            return root + v
        if port_zero and re.fullmatch(r"[0-9.]+:[0-9]+", v):
            return v.rsplit(":", 1)[0] + ":0"
        return v

    moved = {k: move(v) for k, v in config.items()}
    path = os.path.join(root, "etc", "embert", f"{name}.scratch.json")
    with open(path, "w") as f:
        json.dump(moved, f, indent=2)
    return path, config, moved


def make_runtime_dirs(root):
    """What systemd makes for the units (RuntimeDirectory=, StateDirectory=)."""
    for d in ("run/embert", "var/lib/embert/embertd", "var/lib/embert/embert-sim"):
        os.makedirs(os.path.join(root, d), exist_ok=True)


def start_installed(root, name, config, log_dir):
    """Starts root/usr/bin/<daemon> --config `config` with no EMBERT_* variables (so nothing but
    the config names the model, assets and data); returns (process, log file) once it serves."""
    ready = os.path.join(log_dir, f"{name}.ready")
    log = open(os.path.join(log_dir, f"{name}.log"), "w+")
    env = {k: v for k, v in os.environ.items() if not k.startswith("EMBERT_")}
    env.update(OMP_NUM_THREADS="1", LP_NUM_THREADS="1")
    argv = [os.path.join(root, "usr", "bin", DAEMONS[name][0])] + DAEMONS[name][1:]
    proc = subprocess.Popen(argv + ["--config", config, "--ready-file", ready], stdout=log,
                            stderr=subprocess.STDOUT, env=env, cwd=root)
    deadline = time.monotonic() + 60
    while not os.path.exists(ready):
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            log.seek(0)
            raise RuntimeError(f"{name} did not start: {log.read()}")
        time.sleep(0.05)
    return proc, log


def stop(proc, timeout=30):
    """SIGTERM, then the exit code (the daemons drain and exit 0)."""
    proc.terminate()
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


def scratch_dir(prefix):
    return tempfile.mkdtemp(prefix=prefix, dir="/tmp")


def remove(path):
    shutil.rmtree(path, ignore_errors=True)
