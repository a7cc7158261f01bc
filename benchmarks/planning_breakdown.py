"""Where a gradient-MPC `select_action` spends its time, at the paper's configuration.

A gradient-MPC step encodes the current frame, calls the policy prior once per horizon step, and runs
`gradient_iterations` forward+backward passes of the dynamics over the horizon. This prints the median
milliseconds of each part, and splits one forward+backward pass into its matrix products (each Linear's
forward and input-gradient product on the model's weights) and the rest, timed on a dynamics model of the
same structure but small widths whose weights fit in the core's cache: the cost of its ~2,000 operator
calls (about 1,100 that compute), which no faster matrix product removes. Parts are timed round-robin in one process, so a
slower spell of a shared machine hits all of them alike; the last line is one JSON object. Usage:

    python benchmarks/planning_breakdown.py [--rounds 30] [--threads 1] [--device cuda]
"""

import argparse
import json
import statistics
import time
from collections.abc import Callable

import torch
import torch.nn.functional as F  # noqa: N812
from planning import planning_policy  # this folder's sibling benchmark
from torch import nn

from lerobot_slotmpc.hardware import describe as describe_hardware
from lerobot_slotmpc.models import ActionConditionedPredictor
from lerobot_slotmpc.planning.objectives import goal_cost


def forward_backward(
    dynamics: ActionConditionedPredictor, cost: Callable, slots: torch.Tensor, horizon: int
) -> Callable:
    """One gradient-MPC iteration: roll `horizon` actions out and differentiate the last slots' goal cost."""
    actions = torch.zeros(slots.shape[0], horizon, dynamics.action_proj.in_features, device=slots.device)

    def run():
        plan = actions.clone().requires_grad_()
        torch.autograd.grad(cost(dynamics.rollout(slots, plan)[:, -1:]).sum(), plan)

    return run


def matrix_products(dynamics: ActionConditionedPredictor, tokens: int, horizon: int) -> Callable:
    """The matrix products of one forward+backward pass: every Linear's x W^T + b and g W, `horizon` times."""
    linears = [module for module in dynamics.modules() if isinstance(module, nn.Linear)]
    device = linears[0].weight.device
    inputs = [torch.randn(tokens, linear.in_features, device=device) for linear in linears]
    grads = [torch.randn(tokens, linear.out_features, device=device) for linear in linears]

    def run():
        for _ in range(horizon):
            for linear, x, g in zip(linears, inputs, grads, strict=True):
                F.linear(x, linear.weight, linear.bias)
                g @ linear.weight

    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--rounds", type=int, default=30, help="timed rounds after 3 warm-up rounds")
    parser.add_argument("--threads", type=int, help="torch.set_num_threads on the CPU (default: torch's)")
    args = parser.parse_args()
    if args.device == "cpu" and args.threads:
        torch.set_num_threads(args.threads)
    policy = planning_policy("gradient", "float32", args.device, {})
    config, device = policy.config, args.device
    horizon, iterations = config.gradient_horizon, config.gradient_iterations
    frame = torch.rand(1, 3, 64, 64, device=device)
    observation = {config.image_key: frame, config.goal_image_key: torch.rand_like(frame)}
    with torch.no_grad():
        slots = policy.scene.encode_frame(frame)
        cost = goal_cost(config.objective, policy.scene, policy.scene.encode_frame(torch.rand_like(frame)))
    small = ActionConditionedPredictor(
        slot_dim=slots.shape[-1],
        action_dim=policy.dynamics.action_proj.in_features,
        token_dim=64,
        head_dim=8,
        mlp_dim=256,
    ).to(device)
    parts = {
        "select_action": lambda: policy.select_action(observation),
        "encode_frame": lambda: policy.scene.encode_frame(frame, slots),
        "prior": lambda: policy.prior(slots),
        "forward_backward": forward_backward(policy.dynamics, cost, slots, horizon),
        "forward_backward_matmuls": matrix_products(policy.dynamics, slots.shape[1], horizon),
        "forward_backward_small_widths": forward_backward(small, cost, slots, horizon),
    }
    grad_parts = ("forward_backward", "forward_backward_small_widths")
    policy.reset()
    times = {name: [] for name in parts}
    for i in range(3 + args.rounds):
        for name, part in parts.items():
            with torch.inference_mode(name not in grad_parts), torch.set_grad_enabled(name in grad_parts):
                start = time.perf_counter()
                part()
                if device == "cuda":
                    torch.cuda.synchronize()
                if i >= 3:
                    times[name].append((time.perf_counter() - start) * 1000)
    result = {
        "device": describe_hardware(device),
        "threads": torch.get_num_threads(),
        "horizon": horizon,
        "iterations": iterations,
    }
    result |= {f"{name}_ms": round(statistics.median(values), 2) for name, values in times.items()}
    parts_sum = (
        result["encode_frame_ms"] + horizon * result["prior_ms"] + iterations * result["forward_backward_ms"]
    )
    result["sum_of_parts_ms"] = round(parts_sum, 1)
    for name, value in result.items():
        print(f"{name}: {value}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
