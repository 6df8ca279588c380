"""Loads the robot's URDF in PyBullet and compares PyBullet's forward kinematics with the
program's: for every sample (joint angles and the program's frame of every link, world
frame), sets the arm's joints in PyBullet and reads each link's URDF frame back.
Prints one JSON line with the largest errors; exit 0 when every link of every sample is
within the tolerances, 1 (with the worst case named) otherwise.

usage: python3 tests/urdf_check.py SAMPLES.json
SAMPLES.json: {"urdf": PATH, "tolerance_m": T, "tolerance_rad": R,
               "samples": [{"q": [5 angles], "links": {NAME: [x, y, z, qx, qy, qz, qw]}}]}
"""
import json
import math
import sys

import pybullet as p


def angle_between(a, b):
    """The angle of the rotation from quaternion a to b (x, y, z, w), radians: from the
    relative rotation's vector part (acos of a dot product loses precision near 0)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    # conj(a) * b
    w = aw * bw + ax * bx + ay * by + az * bz
    x = aw * bx - ax * bw - ay * bz + az * by
    y = aw * by + ax * bz - ay * bw - az * bx
    z = aw * bz - ax * by + ay * bx - az * bw
    return 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


def main(path):
    with open(path) as f:
        spec = json.load(f)
    p.connect(p.DIRECT)
    body = p.loadURDF(spec["urdf"], useFixedBase=True)
    joints, links = {}, {}
    for i in range(p.getNumJoints(body)):
        info = p.getJointInfo(body, i)
        joints[info[1].decode()] = i
        links[info[12].decode()] = i
    arm = [joints[f"arm_joint_{k}"] for k in range(1, 6)]
    worst = {"position_m": 0.0, "angle_rad": 0.0, "where": None}
    checked = 0
    for n, sample in enumerate(spec["samples"]):
        for index, q in zip(arm, sample["q"]):
            p.resetJointState(body, index, q)
        for name, want in sample["links"].items():
            if name not in links:
                continue  # the root link (`world`) is PyBullet's base
            state = p.getLinkState(body, links[name], computeForwardKinematics=True)
            pos, orn = state[4], state[5]
            dp = math.dist(pos, want[:3])
            da = angle_between(orn, want[3:])
            checked += 1
            if dp > worst["position_m"]:
                worst["position_m"] = dp
                worst["where"] = f"sample {n}, {name}"
            worst["angle_rad"] = max(worst["angle_rad"], da)
            if dp > spec["tolerance_m"] or da > spec["tolerance_rad"]:
                print(
                    f"sample {n} q={sample['q']}: {name} is {dp * 1e3:.4f} mm and "
                    f"{da:.5f} rad from the program's frame (PyBullet {pos} {orn}, ours {want})"
                )
                return 1
    expected = {name for name in spec["samples"][0]["links"]} - {"world"}
    missing = sorted(expected - set(links))
    if missing:
        print(f"PyBullet has no link {missing}")
        return 1
    worst["links_checked"] = checked
    worst["samples"] = len(spec["samples"])
    print(json.dumps(worst))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
