"""scripts/demo on the build as it is (EMBERT_DEMO_SETUP=0) with the ALFRED folder absent: it
falls back to the procedural task generated/valid_seen/0, runs it with the shipped model for 3
steps and leaves an H.264 recording. About 15 s."""
import os
import subprocess
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("EMBERT_BINARY_DIR", os.path.join(ROOT, "build"))


class DemoTest(unittest.TestCase):
    def test_without_alfred_data_the_demo_runs_a_procedural_task(self):
        if not os.path.isfile(os.path.join(ROOT, "models", "embert-small", "model.safetensors")):
            self.skipTest("models/embert-small is not in this checkout")
        with tempfile.TemporaryDirectory() as tmp:
            out = os.path.join(tmp, "rec")
            env = dict(os.environ, EMBERT_BUILD_DIR=BUILD, EMBERT_DEMO_SETUP="0", EMBERT_DEMO_MAX_STEPS="3",
                       EMBERT_ALFRED_DIR=os.path.join(tmp, "no-alfred-here"), EMBERT_DEMO_OUT=out)
            r = subprocess.run([os.path.join(ROOT, "scripts", "demo")], env=env, capture_output=True, text=True,
                               timeout=300)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            self.assertIn("running the procedural task generated/valid_seen/0", r.stderr)
            self.assertIn("task generated/valid_seen/0 (annotation 0)", r.stdout)
            self.assertRegex(r.stdout, r"result: .* end (stop|max_steps|max_failures)")
            (episode,) = os.listdir(out)
            self.assertEqual(episode, "generated__valid_seen__0__ann0")
            self.assertTrue(os.path.getsize(os.path.join(out, episode, "episode.mp4")) > 0)


if __name__ == "__main__":
    unittest.main()
