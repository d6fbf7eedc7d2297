"""Measure candidate physics settings: statics accuracy, settling, teleport safety, speed.

    .venv/bin/python benchmarks/physics_params.py [--episodes 40] [--json docs/physics_params.json]

For each candidate SceneConfig it reports
- the statics limit found by bisection for each scenario of `bridgecraft.sim.statics`
  (exact statics says 1.000: the overhang at which the centre of mass is over the edge),
- on random in-valley actions (whole episodes, seeded): mean settle steps, the share of
  settles that hit the step cap, the share of teleports that needed a lift, and the peak
  upward block speed after a teleport (falling never makes it large; a block pushed out of
  an overlap does),
- the oracle's success on random widths, and env-steps per second on one core.
The results are the basis of the defaults in SceneConfig; docs/PHYSICS.md discusses them.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np

from bridgecraft.bench.env_speed import random_action
from bridgecraft.config import SceneConfig
from bridgecraft.design import design
from bridgecraft.env import BridgeEnv
from bridgecraft.sim.statics import SCENARIOS, run_scenario

BASE = SceneConfig()
CANDIDATES = {
    "default (planar, dt 8 ms, elliptic, lift)": BASE,
    "dt 2 ms": replace(BASE, timestep=0.002),
    "dt 4 ms": replace(BASE, timestep=0.004),
    "dt 10 ms": replace(BASE, timestep=0.010),
    "pyramidal cone": replace(BASE, cone="pyramidal"),
    "free joints": replace(BASE, joint="free"),
    "overlap resolved by physics": replace(BASE, overlap="resolve"),
}
BISECTION_STEPS = 10


def statics_limit(config: SceneConfig, name: str) -> float:
    low, high = 0.5, 1.5  # stands at low, falls at high
    for _ in range(BISECTION_STEPS):
        middle = (low + high) / 2
        try:
            stood = run_scenario(config, name, middle)
        except AssertionError:  # neither clearly stood nor fell: at the limit
            return middle
        low, high = (middle, high) if stood else (low, middle)
    return (low + high) / 2


def random_workload(config: SceneConfig, episodes: int) -> dict:
    env = BridgeEnv(config)
    rng = np.random.default_rng(0)
    settle, caps, lifted, peaks = [], 0, 0, []
    start = time.perf_counter()
    for episode in range(episodes):
        env.reset(seed=episode, options={"hard_case_prob": 0.5})
        for _ in range(env.task.horizon):
            info = env.step(random_action(env, rng))[4]
            settle.append(info["settle_steps"])
            caps += info["settle_cap_hit"]
            lifted += info["lifted"] > 0
            peaks.append(info["peak_rise_speed"])
    elapsed = time.perf_counter() - start
    steps = len(settle)
    return {
        "mean_settle_steps": float(np.mean(settle)),
        "mean_settle_seconds": float(np.mean(settle) * config.timestep),
        "cap_hit_rate": caps / steps,
        "lift_rate": lifted / steps,
        "peak_rise_speed_p99": float(np.percentile(peaks, 99)),
        "peak_rise_speed_max": float(np.max(peaks)),
        "random_env_steps_per_s_one_core": steps / elapsed,
    }


def oracle_success(config: SceneConfig, count: int = 100) -> float:
    env = BridgeEnv(config)
    rng = np.random.default_rng(1)
    built = 0
    for _ in range(count):
        gap, center = rng.uniform(0.06, 0.42), rng.uniform(-0.05, 0.05)
        env.reset(seed=0, options={"gap": gap, "center": center})
        info = {}
        for instruction in design(gap, center, config, env.task):
            info = env.step(env.encode(instruction))[4]
        built += info["success"]
    return built / count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--json", default=None, help="also write the figures here")
    args = parser.parse_args()
    results = {}
    header = ("| candidate | " + " | ".join(f"limit {n}" for n in SCENARIOS)
              + " | settle steps (s) | cap hits | lifted | peak upward speed p99 / max (m/s)"
              " | oracle success | env-steps/s (1 core) |")
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    for label, config in CANDIDATES.items():
        row = {"limits": {n: statics_limit(config, n) for n in SCENARIOS}}
        row.update(random_workload(config, args.episodes))
        row["oracle_success"] = oracle_success(config)
        results[label] = row
        limits = " | ".join(f"{v:.3f}" for v in row["limits"].values())
        print(f"| {label} | {limits} | {row['mean_settle_steps']:.1f} "
              f"({row['mean_settle_seconds']:.2f}) | {row['cap_hit_rate']:.2%} | "
              f"{row['lift_rate']:.0%} | {row['peak_rise_speed_p99']:.2f} / "
              f"{row['peak_rise_speed_max']:.2f} | {row['oracle_success']:.0%} | "
              f"{row['random_env_steps_per_s_one_core']:.0f} |", flush=True)
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(results, handle, indent=2)


if __name__ == "__main__":
    main()
