"""Seconds per SAVi training step of a profile's model, per cost lever, measured round-robin in one process.

Each variant is the profile's SAVi (the `policy:` fields of its savi.yaml) with some fields changed; a step is
forward, backward, gradient clipping and Adam on random 64x64 clips of `savi_frames` frames. Calls go
round-robin over the variants, so a slower spell of a shared machine hits all of them alike; the last line
is one JSON object of median seconds per step. Usage:

    python benchmarks/savi_step.py [--config configs/cpu/button-press-v3/savi.yaml] [--batch-size 8]
        [--steps 4] [--variant NAME FIELD=VALUE ...] ...
"""

import argparse
import json
import statistics
import time
from pathlib import Path

import torch
import yaml
from planning import parse_settings  # this folder's sibling benchmarks
from train_throughput import make_policy, random_batch

# The cost levers of the cpu profile, undone one at a time: with both, without either, and each alone.
DEFAULT_VARIANTS = {
    "full resolution": {"encoder_downsample": 1, "decoder_resolution": None},
    "encoder_downsample=2": {"encoder_downsample": 2, "decoder_resolution": None},
    "decoder_resolution=32": {"encoder_downsample": 1, "decoder_resolution": 32},
    "both": {"encoder_downsample": 2, "decoder_resolution": 32},
}
# Fields of a profile's savi.yaml that describe what it trains, not the model.
NOT_MODEL_FIELDS = ("type", "stage", "push_to_hub", "path")


def profile_fields(config: Path) -> dict:
    policy = yaml.safe_load(config.read_text())["policy"]
    return {field: value for field, value in policy.items() if field not in NOT_MODEL_FIELDS}


def step_seconds(policy, optimizer, batch) -> float:
    start = time.perf_counter()
    loss, _ = policy(batch)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(policy.get_optim_params(), policy.config.grad_clip_norm)
    optimizer.step()
    optimizer.zero_grad()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=Path("configs/cpu/button-press-v3/savi.yaml"))
    parser.add_argument("--batch-size", type=int, default=8)
    parser.add_argument("--steps", type=int, default=4, help="timed steps per variant, after one warm-up")
    parser.add_argument(
        "--variant", nargs="+", action="append", metavar=("NAME", "FIELD=VALUE"), help="replaces the defaults"
    )
    args = parser.parse_args()
    variants = (
        {name: parse_settings(pairs) for name, *pairs in args.variant} if args.variant else DEFAULT_VARIANTS
    )
    base = profile_fields(args.config)
    runs = {}
    for name, changes in variants.items():
        torch.manual_seed(0)
        policy = make_policy("savi", **(base | changes))
        optimizer = policy.config.get_optimizer_preset().build(list(policy.get_optim_params()))
        runs[name] = (policy, optimizer, random_batch(policy, args.batch_size, "cpu"))
    times = {name: [] for name in runs}
    for i in range(1 + args.steps):
        for name, run in runs.items():
            seconds = step_seconds(*run)
            if i:
                times[name].append(seconds)
    result = {"config": str(args.config), "batch_size": args.batch_size, "threads": torch.get_num_threads()}
    for name, values in times.items():
        result[name] = round(statistics.median(values), 3)
        print(f"{name}: {result[name]} s per SAVi step", flush=True)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
