from lerobot_slotmpc.hardware import cpu_description, describe

CPUINFO = """processor\t: 0
model name\t: AMD EPYC 9B14
flags\t\t: fpu sse2 avx2 avx512f avx512_bf16
processor\t: 1
model name\t: AMD EPYC 9B14
flags\t\t: fpu sse2 avx2 avx512f avx512_bf16
"""


def test_the_cpu_is_named_with_its_vector_extensions():
    assert cpu_description(CPUINFO, 2) == "2-core AMD EPYC 9B14 (AVX2, AVX-512, AVX512-BF16)"
    without = CPUINFO.replace(" avx512f avx512_bf16", "")
    assert cpu_description(without, 2) == "2-core AMD EPYC 9B14 (AVX2, no AVX-512)"


def test_this_machine_is_described_with_its_core_count():
    assert describe("cpu").split("-core ")[0].isdigit()
