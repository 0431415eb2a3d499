"""deploy/k8s/ and deploy/haproxy.cfg, checked without a cluster: every manifest field against the
Kubernetes API models (k8s_check.py), a misspelled field, a wrong type and a missing required
field refused, the names that tie the manifests together, and both HAProxy configurations
through `haproxy -c`. About 2 s."""
import copy
import glob
import os
import re
import subprocess
import sys
import tempfile
import unittest

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
K8S = os.path.join(ROOT, "deploy", "k8s")
sys.path.insert(0, HERE)
import k8s_check  # noqa: E402


def load(name):
    with open(os.path.join(K8S, name), encoding="utf-8") as f:
        return {(d["kind"], d["metadata"]["name"]): d for d in yaml.safe_load_all(f) if d}


def container(workload):
    return workload["spec"]["template"]["spec"]["containers"][0]


def haproxy_check(path, env=None):
    return subprocess.run(["haproxy", "-c", "-f", path], capture_output=True, text=True,
                          env=dict(os.environ, **(env or {})))


class ManifestModelTest(unittest.TestCase):
    def test_every_manifest_is_valid(self):
        files = sorted(glob.glob(os.path.join(K8S, "*.yaml")))
        self.assertEqual([os.path.basename(f) for f in files],
                         ["balancer.yaml", "embert-sim.yaml", "embertd.yaml", "eval-job.yaml",
                          "eval-merge.yaml"])
        for path in files:
            docs, problems = k8s_check.check_file(path)
            self.assertTrue(docs, path)
            self.assertEqual(problems, [], path)
        run = subprocess.run([sys.executable, os.path.join(HERE, "k8s_check.py"), *files],
                             capture_output=True, text=True)
        self.assertEqual((run.returncode, run.stdout), (0, ""))

    def statefulset(self):
        return copy.deepcopy(load("embertd.yaml")[("StatefulSet", "embertd")])

    def test_misspelled_field_is_refused(self):
        doc = self.statefulset()
        doc["spec"]["replicsa"] = doc["spec"].pop("replicas")
        self.assertEqual(k8s_check.check_document(doc),
                         ["StatefulSet.spec.replicsa: V1StatefulSetSpec has no field 'replicsa'"])
        doc = self.statefulset()
        container(doc)["volumeMount"] = container(doc).pop("volumeMounts")
        self.assertEqual(k8s_check.check_document(doc),
                         ["StatefulSet.spec.template.spec.containers[0].volumeMount: V1Container has "
                          "no field 'volumeMount'"])

    def test_wrong_type_is_refused(self):
        doc = self.statefulset()
        doc["spec"]["replicas"] = "3"
        container(doc)["args"] = "--listen=0.0.0.0:50051"
        container(doc)["ports"][0]["containerPort"] = True
        self.assertEqual(k8s_check.check_document(doc), [
            "StatefulSet.spec.replicas: '3' is not of type int",
            "StatefulSet.spec.template.spec.containers[0].args: '--listen=0.0.0.0:50051' is not a "
            "list of str",
            "StatefulSet.spec.template.spec.containers[0].ports[0].containerPort: True is not of "
            "type int"])

    def test_missing_required_field_and_unknown_kind_are_refused(self):
        doc = self.statefulset()
        del container(doc)["name"]
        problems = k8s_check.check_document(doc)
        self.assertEqual(len(problems), 1)
        self.assertIn("`name`, must not be `None`", problems[0])
        doc = self.statefulset()
        doc["kind"] = "StatefulSett"
        self.assertIn("kind 'StatefulSett' is no model", k8s_check.check_document(doc)[0])
        with tempfile.NamedTemporaryFile("w", suffix=".yaml") as f:
            yaml.safe_dump_all([doc], f)
            f.flush()
            run = subprocess.run([sys.executable, os.path.join(HERE, "k8s_check.py"), f.name],
                                 capture_output=True, text=True)
        self.assertEqual(run.returncode, 1)
        self.assertIn("document 1 (StatefulSett embertd)", run.stdout)


class ManifestWiringTest(unittest.TestCase):
    """The names and numbers one manifest takes from another."""

    def test_services_select_their_pods(self):
        for name in ("embertd.yaml", "embert-sim.yaml", "balancer.yaml"):
            docs = load(name)
            services = [d for (kind, _), d in docs.items() if kind == "Service"]
            workloads = [d for (kind, _), d in docs.items() if kind in ("StatefulSet", "Deployment")]
            self.assertEqual((len(services), len(workloads)), (1, 1), name)
            pod_labels = workloads[0]["spec"]["template"]["metadata"]["labels"]
            self.assertEqual(services[0]["spec"]["selector"], pod_labels, name)
            self.assertEqual(workloads[0]["spec"]["selector"]["matchLabels"], pod_labels, name)
            ports = {p["name"] for p in container(workloads[0])["ports"]}
            for port in services[0]["spec"]["ports"]:
                self.assertIn(port["targetPort"], ports, name)

    def test_embertd_keeps_its_state_on_its_claim(self):
        docs = load("embertd.yaml")
        sts, svc = docs[("StatefulSet", "embertd")], docs[("Service", "embertd")]
        self.assertEqual(sts["spec"]["serviceName"], svc["metadata"]["name"])
        self.assertEqual(svc["spec"]["clusterIP"], "None")  # headless: a DNS name per replica
        args = dict(a[2:].split("=", 1) for a in container(sts)["args"])
        mounts = {m["name"]: m["mountPath"] for m in container(sts)["volumeMounts"]}
        claims = [c["metadata"]["name"] for c in sts["spec"]["volumeClaimTemplates"]]
        self.assertEqual(mounts[claims[0]], args["state-dir"])

    def test_eval_job_shards_by_completion_index(self):
        docs = load("eval-job.yaml")
        job = docs[("Job", "embert-eval")]
        spec = job["spec"]
        self.assertEqual(spec["completionMode"], "Indexed")
        args = container(job)["args"]
        shard = [a for a in args if a.startswith("--shard=")]
        self.assertEqual(shard, [f"--shard=$(JOB_COMPLETION_INDEX)/{spec['completions']}"])
        self.assertEqual(spec["parallelism"], spec["completions"])
        env = {e["name"]: e for e in container(job)["env"]}
        self.assertEqual(env["JOB_COMPLETION_INDEX"]["valueFrom"]["fieldRef"]["fieldPath"],
                         "metadata.annotations['batch.kubernetes.io/job-completion-index']")
        claim = docs[("PersistentVolumeClaim", "embert-eval-results")]
        volumes = job["spec"]["template"]["spec"]["volumes"]
        self.assertEqual(volumes[0]["persistentVolumeClaim"]["claimName"], claim["metadata"]["name"])
        merge = load("eval-merge.yaml")[("Pod", "embert-eval-merge")]
        self.assertEqual(merge["spec"]["volumes"][0]["persistentVolumeClaim"]["claimName"],
                         claim["metadata"]["name"])
        self.assertIn("embert eval-merge /results/shard-*.json", " ".join(merge["spec"]["containers"][0]["command"]))
        # the balancer's ports are where the shards send their calls
        balancer = load("balancer.yaml")[("Service", "embert-balancer")]
        ports = {p["port"] for p in balancer["spec"]["ports"]}
        for flag in ("--server=", "--sim="):
            address = [a for a in args if a.startswith(flag)][0][len(flag):]
            self.assertEqual(address.split(":")[0], "embert-balancer")
            self.assertIn(int(address.split(":")[1]), ports)


class HAProxyConfigTest(unittest.TestCase):
    def test_single_host_config_is_valid(self):
        run = haproxy_check(os.path.join(ROOT, "deploy", "haproxy.cfg"))
        self.assertEqual(run.returncode, 0, run.stderr)
        self.assertNotIn("WARNING", run.stderr + run.stdout)

    def test_kubernetes_config_is_valid_and_names_the_statefulset(self):
        cfg = load("balancer.yaml")[("ConfigMap", "embert-balancer")]["data"]["haproxy.cfg"]
        with tempfile.NamedTemporaryFile("w", suffix=".cfg") as f:
            f.write(cfg)
            f.flush()
            run = haproxy_check(f.name, {"POD_NAMESPACE": "default"})
        self.assertEqual(run.returncode, 0, run.stderr)
        # no cluster DNS here: the names cannot resolve, and nothing else may be wrong
        warnings = [l for l in run.stderr.splitlines() if "WARNING" in l]
        self.assertTrue(warnings)
        for line in warnings:
            self.assertIn("could not resolve address", line)
        sts = load("embertd.yaml")[("StatefulSet", "embertd")]
        port = container(sts)["ports"][0]["containerPort"]
        servers = re.findall(r"server (embertd-\d) \"(embertd-\d)\.embertd\.\$\{POD_NAMESPACE\}"
                             r"\.svc\.cluster\.local:(\d+)\"", cfg)
        names = [f"embertd-{i}" for i in range(sts["spec"]["replicas"])]
        self.assertEqual(servers, [(n, n, str(port)) for n in names] * 2)  # both backends
        # the header, the hash and the retries of deploy/haproxy.cfg
        with open(os.path.join(ROOT, "deploy", "haproxy.cfg"), encoding="utf-8") as f:
            local = f.read()
        for line in ("balance hdr(x-embert-session)", "hash-type consistent",
                     "retry-on conn-failure empty-response response-timeout",
                     "tcp-check expect binary 00000000020801"):
            self.assertIn(line, cfg)
            self.assertIn(line, local)
        send = re.findall(r"tcp-check send-binary (\w+)", local)
        self.assertEqual(re.findall(r"tcp-check send-binary (\w+)", cfg), send)


if __name__ == "__main__":
    unittest.main()
