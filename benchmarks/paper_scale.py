"""What the paper-scale training runs cost: compute and GPU memory per stage, estimated from one sample.

For each Slot-MPC stage and GC-BC at the paper's model configuration, counts the matmul/conv FLOPs of one
training sample's forward and backward pass (torch's FlopCounterMode) and the bytes autograd keeps for the
backward pass (saved-tensor hooks), then scales them to the batch size and step count of
configs/<task>/<stage>.yaml. Memory adds the weights, gradients and Adam state; it leaves out the CUDA
context and allocator slack (about 0.5-1 GiB). Hours are at the sustained throughput given by --tflops
(an assumption, not a measurement: measure yours with train_throughput.py --device cuda). Usage:

    python benchmarks/paper_scale.py [--task button-press-v3] [--tflops 10]

The last line is one JSON object.
"""

import argparse
import json
from pathlib import Path

import torch
import yaml
from torch.utils.flop_counter import FlopCounterMode
from train_throughput import make_policy, random_batch  # this folder's sibling benchmark

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
ACTION_DIMS = {"button-press-v3": 4, "lever-pull-v3": 4, "stack": 7, "square_d1": 7}
BYTES_PER_FLOAT = 4


def per_sample_cost(policy) -> tuple[float, int]:
    """FLOPs of one sample's forward + backward pass, and the bytes saved for its backward pass."""
    saved: dict[tuple, int] = {}

    def pack(tensor):
        key = (tensor.data_ptr(), tensor.shape, tensor.dtype)
        saved[key] = tensor.numel() * tensor.element_size()
        return tensor

    counter = FlopCounterMode(display=False)
    with counter, torch.autograd.graph.saved_tensors_hooks(pack, lambda tensor: tensor):
        loss, _ = policy(random_batch(policy, 1, "cpu"))
        loss.backward()
    return counter.get_total_flops(), sum(saved.values())


def stage_estimate(task: str, name: str, tflops: float) -> dict:
    def read(config: str) -> dict:
        return yaml.safe_load((CONFIGS / task / f"{config}.yaml").read_text())

    config_file = read(name)
    # Later stages inherit the model settings of the SAVi stage's checkpoint.
    policy_fields = {**(read("savi")["policy"] if name != "gcbc" else {}), **config_file["policy"]}
    not_model = ("type", "path", "stage", "push_to_hub")
    model_fields = {k: v for k, v in policy_fields.items() if k not in not_model}
    policy = make_policy(name, action_dim=ACTION_DIMS[task], **model_fields)
    flops, activation_bytes = per_sample_cost(policy)
    batch, steps = config_file["batch_size"], config_file["steps"]
    trained = sum(p.numel() for p in policy.get_optim_params())
    total = sum(p.numel() for p in policy.parameters())
    # Weights of every module, plus gradient and two Adam moments of the trained ones.
    state_bytes = BYTES_PER_FLOAT * (total + 3 * trained)
    run_flops = flops * batch * steps
    return {
        "stage": name,
        "batch_size": batch,
        "steps": steps,
        "gflop_per_step": round(flops * batch / 1e9, 1),
        "memory_gib": round((activation_bytes * batch + state_bytes) / 2**30, 2),
        "run_pflop": round(run_flops / 1e15, 1),
        "hours_at_tflops": round(run_flops / (tflops * 1e12) / 3600, 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", choices=sorted(ACTION_DIMS), default="button-press-v3")
    parser.add_argument("--tflops", type=float, default=10.0, help="assumed sustained TFLOP/s of the GPU")
    args = parser.parse_args()
    torch.manual_seed(0)
    estimates = [
        stage_estimate(args.task, name, args.tflops) for name in ("savi", "dynamics", "policy", "gcbc")
    ]
    print(f"{args.task}, paper configuration; hours at an assumed {args.tflops:g} TFLOP/s sustained")
    print("| stage | batch | steps | GFLOP/step | memory (GiB) | PFLOP/run | hours |")
    print("|---|---|---|---|---|---|---|")
    for e in estimates:
        print(
            f"| {e['stage']} | {e['batch_size']} | {e['steps']} | {e['gflop_per_step']} | {e['memory_gib']} "
            f"| {e['run_pflop']} | {e['hours_at_tflops']} |"
        )
    print(json.dumps({"task": args.task, "tflops": args.tflops, "stages": estimates}))


if __name__ == "__main__":
    main()
