"""Checks the deployment files offline: every Kubernetes manifest against the API schemas of
Kubernetes 1.29 (kubernetes-validate, strict: unknown fields are errors), the shards and the
merge agreeing with each other, the merge's wait actually waiting (its script run against a
folder of shard manifests), the GPU variant's requests, and the Containerfile the manifests
name. Prints one line per check; exits 1 with what is wrong.

    python tests/deploy_check.py REPO_ROOT
"""

import glob
import os
import re
import subprocess
import sys
import tempfile
import time

import kubernetes_validate
import yaml

MIN_K8S = "1.29"
root = sys.argv[1]
k8s = os.path.join(root, "examples", "deploy", "k8s")
problems = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        problems.append(what)


docs = {}
for path in sorted(glob.glob(os.path.join(k8s, "*.yaml"))):
    with open(path, encoding="utf-8") as f:
        text = f.read()
    check(f"Kubernetes {MIN_K8S} or later" in text or f"Kubernetes {MIN_K8S}+" in text,
          f"{os.path.basename(path)} states the minimum Kubernetes version")
    for doc in yaml.safe_load_all(text):
        if doc is None:
            continue
        name = f"{os.path.basename(path)}: {doc['kind']}/{doc['metadata']['name']}"
        try:
            kubernetes_validate.validate(doc, MIN_K8S, strict=True)
            check(True, f"{name} is valid against the Kubernetes {MIN_K8S} schemas")
        except Exception as e:  # ValidationError and friends
            check(False, f"{name}: {e}")
        docs.setdefault(os.path.basename(path), []).append(doc)

claim = docs["volume.yaml"][0]
check(claim["kind"] == "PersistentVolumeClaim" and "ReadWriteMany" in claim["spec"]["accessModes"],
      "volume.yaml defines a ReadWriteMany claim")
claim_name = claim["metadata"]["name"]


def containers(job):
    spec = job["spec"]["template"]["spec"]
    return spec.get("initContainers", []), spec["containers"], spec


def unescape(s):
    """A container argument as the shell sees it: Kubernetes turns $$ into $."""
    return s.replace("$$", "$")


images = set()
merge = docs["merge.yaml"][0]
m_init, m_main, m_spec = containers(merge)
shards_n = None
for variant in ("dataset-cpu.yaml", "dataset-gpu.yaml"):
    job = docs[variant][0]
    spec = job["spec"]
    _, (c,), pod = containers(job)
    images.add(c["image"])
    n = spec["completions"]
    shards_n = shards_n or n
    check(spec["completionMode"] == "Indexed" and spec.get("backoffLimitPerIndex", 0) >= 1,
          f"{variant}: an Indexed Job, each index retried (backoffLimitPerIndex)")
    args = " ".join(c["args"])
    check(f'--shard "${{JOB_COMPLETION_INDEX}}/{n}"' in args,
          f"{variant}: shard k of {n} = JOB_COMPLETION_INDEX of {n} completions")
    check('--out "/data/dataset/shard-${JOB_COMPLETION_INDEX}"' in args,
          f"{variant}: each shard writes /data/dataset/shard-k")
    check(any(v["persistentVolumeClaim"]["claimName"] == claim_name for v in pod["volumes"]),
          f"{variant}: mounts the claim {claim_name}")
    check(n == shards_n, f"{variant}: {n} shards, as the other variant")
    limits = c["resources"].get("limits", {})
    env = {e["name"]: e.get("value", "") for e in c.get("env", [])}
    if variant == "dataset-gpu.yaml":
        check(limits.get("nvidia.com/gpu") == 1, f"{variant}: requests one nvidia.com/gpu")
        check("graphics" in env.get("NVIDIA_DRIVER_CAPABILITIES", "").split(","),
              f"{variant}: NVIDIA_DRIVER_CAPABILITIES includes graphics (Vulkan)")
        check("--adapter gpu" in args, f"{variant}: renders on the GPU only (--adapter gpu)")
    else:
        check("nvidia.com/gpu" not in limits and "--adapter software" in args,
              f"{variant}: no GPU, lavapipe (--adapter software)")

# The merge: it waits for every shard, however it is applied.
check(len(m_init) == 1, "merge.yaml: an init container waits before the merge")
env = {e["name"]: e.get("value", "") for e in m_init[0].get("env", [])}
check(env.get("SHARDS") == str(shards_n), f"merge.yaml: the wait counts {shards_n} shards")
env_main = {e["name"]: e.get("value", "") for e in m_main[0].get("env", [])}
check(env_main.get("SHARDS") == str(shards_n), f"merge.yaml: the merge reads {shards_n} shards")
check(merge["spec"].get("activeDeadlineSeconds", 0) > 0, "merge.yaml: the wait is bounded (activeDeadlineSeconds)")
check(any(v["persistentVolumeClaim"]["claimName"] == claim_name for v in m_spec["volumes"]),
      f"merge.yaml: mounts the claim {claim_name}")
images.update(c["image"] for c in m_init + m_main)

# Run the wait script against a folder: it must not finish before the last shard's manifest.
with tempfile.TemporaryDirectory() as tmp:
    script = unescape(" ".join(m_init[0]["args"])).replace("/data/", tmp + "/").replace("sleep 60", "sleep 0.05")
    for k in range(shards_n - 1):
        os.makedirs(os.path.join(tmp, "dataset", f"shard-{k}"))
        open(os.path.join(tmp, "dataset", f"shard-{k}", "manifest.json"), "w").close()
    p = subprocess.Popen(["/bin/sh", "-c", script], env={"SHARDS": str(shards_n), "PATH": "/usr/bin:/bin"},
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    time.sleep(1.0)
    check(p.poll() is None, f"merge.yaml: with {shards_n - 1} of {shards_n} shards complete the wait goes on")
    last = os.path.join(tmp, "dataset", f"shard-{shards_n - 1}")
    os.makedirs(last)
    open(os.path.join(last, "manifest.json"), "w").close()
    try:
        rc = p.wait(timeout=5)
    except subprocess.TimeoutExpired:
        p.kill()
        rc = None
    check(rc == 0, "merge.yaml: with every shard complete the wait ends")
    merge_args = unescape(" ".join(m_main[0]["args"])).replace("exec isolate", "echo")
    listed = subprocess.run(["/bin/sh", "-c", merge_args], env={"SHARDS": str(shards_n), "PATH": "/usr/bin:/bin"},
                            capture_output=True, text=True).stdout.split()
    wanted = [f"/data/dataset/shard-{k}" for k in range(shards_n)]
    check(listed[2:2 + shards_n] == wanted, f"merge.yaml: merges shard-0 .. shard-{shards_n - 1}")

# The image they name: the Containerfile's.
with open(os.path.join(root, "Containerfile"), encoding="utf-8") as f:
    cf = f.read()
check(len(images) == 1, f"every manifest names one image: {sorted(images)}")
image = next(iter(images))
check(f"-t {image}" in cf, f"the Containerfile builds {image}")
froms = re.findall(r"^FROM\s+(\S+)", cf, re.M)
check(len(froms) >= 2 and "AS build" in cf, "Containerfile: multi-stage (a build stage, a runtime stage)")
final = cf[cf.rfind("\nFROM"):]
check("debian:bookworm-slim" in froms[-1], "Containerfile: runs on a slim Debian")
check("mesa-vulkan-drivers" in final and "libvulkan1" in final, "Containerfile: the runtime has mesa-vulkan-drivers and libvulkan1")
user = re.findall(r"^USER\s+(\S+)", final, re.M)
check(bool(user) and not user[-1].startswith(("0", "root")), "Containerfile: runs as a non-root user")
uid = docs["dataset-cpu.yaml"][0]["spec"]["template"]["spec"]["securityContext"]["runAsUser"]
check(bool(user) and user[-1].split(":")[0] == str(uid), f"Containerfile: its user is the manifests' runAsUser {uid}")
check(re.search(r'^ENTRYPOINT\s+\["isolate"\]', final, re.M) is not None, "Containerfile: the binary is the entrypoint")
check("cargo build --release --locked" in cf, "Containerfile: builds with cargo from the lock file")

# The CI example parses and runs the gate.
with open(os.path.join(root, "examples", "ci", "github-actions.yml"), encoding="utf-8") as f:
    wf = yaml.safe_load(f)
runs = " ".join(s.get("run", "") for s in wf["jobs"]["gate"]["steps"])
for needed in ("mesa-vulkan-drivers", "isolate doctor", "isolate run --json", "isolate compare"):
    check(needed in runs, f"github-actions.yml runs {needed}")

if problems:
    print(f"{len(problems)} problem(s)", file=sys.stderr)
    sys.exit(1)
