#!/usr/bin/env bash
# Build a wheel of the repo, install it into a fresh virtual environment, and from a directory
# outside the repository make the paper's three ids and step each once, and find the robot
# files. Exits non-zero if the package is not imported from the wheel, an id cannot be made, a
# step is not a terminated episode with a finite reward, or a robot file is missing.
#   bash benchmarks/check_wheel.sh
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
python3 -m venv "$work/venv"
"$work/venv/bin/python" -m pip install -q --upgrade pip build
"$work/venv/bin/python" -m build -q --wheel --outdir "$work/dist" "$repo" >/dev/null
"$work/venv/bin/pip" install -q "$work"/dist/mtof_gym-*.whl
cd "$work"  # not the repository: scenario files must come from the installed wheel
"$work/venv/bin/python" - <<'PY'
import numpy as np, gymnasium as gym
import mtof_gym, mtof_gym.scenarios.scenario as s
print("installed at", mtof_gym.__file__)
assert "site-packages" in mtof_gym.__file__, mtof_gym.__file__
for env_id in mtof_gym.ENV_IDS:
    env = gym.make(env_id)
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(np.zeros(env.action_space.shape))
    assert terminated and np.isfinite(reward)
    print(f"{env_id}: reward {reward:.4f}, final errors {info['final_errors']}")
# The robot files ship too; the G1's scenario loads without its model (example-robot-data).
assert set(mtof_gym.robot_files()) == {"iCubGazeboV2_5", "g1"}, mtof_gym.robot_files()
assert s.load_scenario("MTOF-G1-Reach-v1").robot == "g1"
# Every registered scenario's file is in the wheel.
assert set(s.scenario_files()) == set(mtof_gym.SCENARIO_IDS), sorted(s.scenario_files())
for sid in mtof_gym.SCENARIO_IDS:
    s.load_scenario(sid)
print(f"{len(mtof_gym.SCENARIO_IDS)} scenario files load from the wheel (v1 and v0)")
# The witnesses ship too, as data of the package.
from mtof_gym.scenarios.witness import load_witness, status
witnessed = [i for i in mtof_gym.SCENARIO_IDS if load_witness(i) is not None]
print(f"{len(witnessed)} witnesses in the wheel:", {i: status(i) for i in witnessed})
env = gym.make("mtof_gym:MTOF-Configuration-v1")  # no explicit import needed
print("ok: all ids made and stepped from", s.scenario_files()["MTOF-Configuration-v1"])
PY
