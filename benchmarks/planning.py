"""Planning latency of `select_action` at the paper's configuration, per planner and planning dtype.

Builds randomly initialised policies (4 slots x 128, predictor 4 x 256, 64x64 images), calls `select_action`
under `torch.inference_mode()` as lerobot-eval does (current-frame encoding plus planning; the goal image is
encoded once), and prints the median milliseconds per call after warm-up; the last line is one JSON object.
Calls go round-robin over the configurations, so a slower spell of a shared machine hits all of them alike.
On the CPU it uses torch's default thread count (all cores), as lerobot-eval does; `--threads 1` measures
planning that leaves the other cores to a simulator or robot I/O running at the same time. `--set` changes
planner settings (the time/quality knobs such as `mppi_samples` or `gradient_iterations`) for every run;
each `--compare` entry is one more setting on top of `--set`, timed in the same round robin. With
`compile_planner=true` the first call, which compiles, is reported apart (`..._first_call_s`).
Usage:

    python benchmarks/planning.py [--calls 10] [--threads 1] [--device cuda] [--dtypes float32 bfloat16]
                                  [--planners gradient mppi none] [--set mppi_samples=32 gradient_horizon=15]
                                  [--compare gradient_optimizer=adam,gradient_step_size=0.2 ...]
"""

import argparse
import json
import statistics
import time

import torch
from train_throughput import make_policy  # this folder's sibling benchmark

from lerobot_slotmpc import SlotMPCPolicy
from lerobot_slotmpc.configuration_slot_mpc import PLANNING_DTYPES
from lerobot_slotmpc.evaluation.planning_quality import parse_settings
from lerobot_slotmpc.hardware import describe as describe_hardware

PLANNERS = {"gradient": "gradient_ms", "mppi": "mppi_ms", "none": "policy_only_ms"}


def planning_policy(planner: str, dtype: str, device: str, settings: dict) -> SlotMPCPolicy:
    torch.manual_seed(0)
    policy = make_policy("savi", device, planner=planner, planning_dtype=dtype, **settings).eval()
    # Slot-change statistics as a trained cOCVP holds them, so that cost_metric=whitened can plan.
    metric = policy.dynamics.change_metric
    metric.observe(torch.randn(256, metric.second_moment.shape[0], device=device))
    return policy


def parse_benchmark_settings(pairs: list[str]) -> dict:
    """`FIELD=VALUE` pairs -> config overrides, other than the planner and dtype this benchmark sets itself."""
    try:
        settings = parse_settings(pairs)
    except ValueError as error:
        raise SystemExit(f"--set/--compare: {error}") from None
    if {"planner", "planning_dtype"} & set(settings):
        raise SystemExit(
            "--set/--compare take settings other than planner/planning_dtype (see --planners, --dtypes)"
        )
    return settings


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
    parser.add_argument("--threads", type=int, help="torch.set_num_threads on the CPU (default: torch's)")
    parser.add_argument("--dtypes", nargs="+", default=list(PLANNING_DTYPES), choices=PLANNING_DTYPES)
    parser.add_argument("--planners", nargs="+", default=list(PLANNERS), choices=PLANNERS)
    parser.add_argument("--set", nargs="+", default=[], metavar="FIELD=VALUE", help="planner settings")
    parser.add_argument(
        "--compare",
        action="append",
        default=[],
        metavar="FIELD=VALUE[,FIELD=VALUE...]",
        help="one more setting to time, on top of --set (repeat for more)",
    )
    args = parser.parse_args()
    settings = parse_benchmark_settings(args.set)
    variants = [settings] + [{**settings, **parse_benchmark_settings(e.split(","))} for e in args.compare]
    if args.device == "cpu" and args.threads:
        torch.set_num_threads(args.threads)
    configurations = [
        (v, planner, dtype)
        for v in range(len(variants))
        for dtype in args.dtypes
        for planner in args.planners
    ]
    policies = {(v, p, d): planning_policy(p, d, args.device, variants[v]) for v, p, d in configurations}
    config = policies[configurations[0]].config
    observation = {
        key: torch.rand(1, 3, 64, 64, device=args.device) for key in (config.image_key, config.goal_image_key)
    }
    times, first_calls = {c: [] for c in configurations}, {}
    for policy in policies.values():
        policy.reset()
    for i in range(args.warmup + args.calls):
        for c, policy in policies.items():
            elapsed = timed_call(policy, observation, args.device)
            if i == 0:
                first_calls[c] = elapsed  # with compile_planner: compilation included
            elif i >= args.warmup:
                times[c].append(elapsed)
    result = {
        "device": describe_hardware(args.device),
        "threads": torch.get_num_threads(),
        "settings": settings,
    }
    if args.compare:
        result["compare"] = [{"settings": variant} for variant in variants[1:]]
    for (v, planner, dtype), values in times.items():
        key = PLANNERS[planner] if dtype == "float32" else f"{PLANNERS[planner]}_{dtype}"
        ms = round(statistics.median(values), 1)
        entry = result if v == 0 else result["compare"][v - 1]
        entry[key] = ms
        label = "" if v == 0 else " " + args.compare[v - 1]
        print(f"{planner} ({dtype}){label}: {ms} ms per select_action", flush=True)
        if variants[v].get("compile_planner"):
            entry[f"{key}_first_call_s"] = round(first_calls[v, planner, dtype] / 1000, 1)
            print(f"  first call, compiling: {first_calls[v, planner, dtype] / 1000:.1f} s", flush=True)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
