"""The machine a time was measured on, in words: CPUs of one name differ 2-4x in speed on this work (some
have AVX-512 and AVX512-BF16/AMX, some only AVX2), so every reported time names the CPU and its vector
extensions, or the GPU."""

import os
import platform
from pathlib import Path

import torch

# The vector extensions that change how fast the planner and training run, as /proc/cpuinfo flags them.
VECTOR_FLAGS = {"avx2": "AVX2", "avx512f": "AVX-512", "avx512_bf16": "AVX512-BF16", "amx_tile": "AMX"}


def cpu_description(cpuinfo: str, cores: int) -> str:
    """E.g. "2-core AMD EPYC (AVX2, AVX-512, AVX512-BF16)" from the text of /proc/cpuinfo."""
    fields = {}
    for line in cpuinfo.splitlines():  # one block per core, alike: the first of each field
        key, colon, value = line.partition(":")
        if colon:
            fields.setdefault(key.strip(), value.strip())
    model = fields.get("model name") or platform.processor() or "CPU"
    flags = set(fields.get("flags", "").split())
    extensions = [name for flag, name in VECTOR_FLAGS.items() if flag in flags]
    if flags and "avx512f" not in flags:
        extensions.append("no AVX-512")
    return f"{cores}-core {model}" + (f" ({', '.join(extensions)})" if extensions else "")


def describe(device: str | None = None) -> str:
    """The GPU's name on CUDA (the default where one is present), else the CPU's description, with "no GPU"
    where none is present."""
    if device == "cuda" or (device is None and torch.cuda.is_available()):
        return torch.cuda.get_device_name()
    cpuinfo = Path("/proc/cpuinfo")
    text = cpuinfo.read_text() if cpuinfo.is_file() else ""
    cpu = cpu_description(text, os.cpu_count() or 1)
    return cpu if torch.cuda.is_available() else f"{cpu}, no GPU"
