"""Planning latency of `select_action` at the paper's configuration, per planner.

Builds a randomly initialised policy (4 slots x 128, predictor 4 x 256, 64x64 images), calls `select_action`
under `torch.inference_mode()` as lerobot-eval does (current-frame encoding plus planning; the goal image is
encoded once), and prints the median milliseconds per call after warm-up; the last line is one JSON object.
On the CPU it uses one thread unless told otherwise: in a control loop the simulator or robot I/O needs the
other cores, and on shared cores OpenMP threads wait on preempted peers (measured many times slower).
Usage:

    python benchmarks/planning.py [--calls 10] [--threads 1] [--device cuda]
"""

import argparse
import json
import statistics
import time

import torch
from train_throughput import make_policy  # this folder's sibling benchmark

from lerobot_slotmpc import SlotMPCPolicy

PLANNERS = {"gradient_ms": "gradient", "mppi_ms": "mppi", "policy_only_ms": "none"}


def planning_policy(planner: str, device: str) -> SlotMPCPolicy:
    torch.manual_seed(0)
    return make_policy("savi", device, planner=planner).eval()


def median_ms(policy: SlotMPCPolicy, calls: int, warmup: int, device: str) -> float:
    observation = {
        policy.config.image_key: torch.rand(1, 3, 64, 64, device=device),
        policy.config.goal_image_key: torch.rand(1, 3, 64, 64, device=device),
    }
    times = []
    policy.reset()
    for i in range(warmup + calls):
        start = time.perf_counter()
        with torch.inference_mode():
            policy.select_action(observation)
        if device == "cuda":
            torch.cuda.synchronize()
        if i >= warmup:
            times.append((time.perf_counter() - start) * 1000)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--calls", type=int, default=10, help="timed calls per planner, after warm-up")
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--threads", type=int, default=1, help="torch.set_num_threads on the CPU")
    args = parser.parse_args()
    if args.device == "cpu":
        torch.set_num_threads(args.threads)
    device_name = torch.cuda.get_device_name() if args.device == "cuda" else "cpu"
    result = {"device": device_name, "threads": torch.get_num_threads()}
    for key, planner in PLANNERS.items():
        result[key] = round(
            median_ms(planning_policy(planner, args.device), args.calls, args.warmup, args.device), 1
        )
        print(f"{planner}: {result[key]} ms per select_action", flush=True)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
