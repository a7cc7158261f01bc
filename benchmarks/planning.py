"""Planning latency of `select_action` at the paper's configuration, per planner and planning dtype.

Builds randomly initialised policies (4 slots x 128, predictor 4 x 256, 64x64 images), calls `select_action`
under `torch.inference_mode()` as lerobot-eval does (current-frame encoding plus planning; the goal image is
encoded once), and prints the median milliseconds per call after warm-up; the last line is one JSON object.
Calls go round-robin over the configurations, so a slower spell of a shared machine hits all of them alike.
On the CPU it uses one thread unless told otherwise: in a control loop the simulator or robot I/O needs the
other cores, and on shared cores OpenMP threads wait on preempted peers (measured many times slower).
Usage:

    python benchmarks/planning.py [--calls 10] [--threads 1] [--device cuda] [--dtypes float32 bfloat16]
"""

import argparse
import json
import statistics
import time

import torch
from train_throughput import make_policy  # this folder's sibling benchmark

from lerobot_slotmpc import SlotMPCPolicy
from lerobot_slotmpc.configuration_slot_mpc import PLANNING_DTYPES

PLANNERS = {"gradient": "gradient_ms", "mppi": "mppi_ms", "none": "policy_only_ms"}


def planning_policy(planner: str, dtype: str, device: str) -> SlotMPCPolicy:
    torch.manual_seed(0)
    return make_policy("savi", device, planner=planner, planning_dtype=dtype).eval()


def timed_call(policy: SlotMPCPolicy, observation: dict[str, torch.Tensor], device: str) -> float:
    start = time.perf_counter()
    with torch.inference_mode():
        policy.select_action(observation)
    if device == "cuda":
        torch.cuda.synchronize()
    return (time.perf_counter() - start) * 1000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--calls", type=int, default=10, help="timed calls per configuration, after warm-up")
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--threads", type=int, default=1, help="torch.set_num_threads on the CPU")
    parser.add_argument("--dtypes", nargs="+", default=list(PLANNING_DTYPES), choices=PLANNING_DTYPES)
    args = parser.parse_args()
    if args.device == "cpu":
        torch.set_num_threads(args.threads)
    configurations = [(planner, dtype) for dtype in args.dtypes for planner in PLANNERS]
    policies = {c: planning_policy(*c, args.device) for c in configurations}
    config = policies[configurations[0]].config
    observation = {
        key: torch.rand(1, 3, 64, 64, device=args.device) for key in (config.image_key, config.goal_image_key)
    }
    times = {c: [] for c in configurations}
    for policy in policies.values():
        policy.reset()
    for i in range(args.warmup + args.calls):
        for c, policy in policies.items():
            elapsed = timed_call(policy, observation, args.device)
            if i >= args.warmup:
                times[c].append(elapsed)
    device_name = torch.cuda.get_device_name() if args.device == "cuda" else "cpu"
    result = {"device": device_name, "threads": torch.get_num_threads()}
    for (planner, dtype), values in times.items():
        key = PLANNERS[planner] if dtype == "float32" else f"{PLANNERS[planner]}_{dtype}"
        result[key] = round(statistics.median(values), 1)
        print(f"{planner} ({dtype}): {result[key]} ms per select_action", flush=True)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
