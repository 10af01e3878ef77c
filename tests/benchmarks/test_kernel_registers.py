"""benchmarks/kernel_registers.py: ptxas's report read per kernel, and Hopper's occupancy from registers."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from kernel_registers import occupancy, parse_ptxas  # noqa: E402

REPORT = """ptxas info    : 0 bytes gmem
ptxas info    : Compiling entry function 'fluid_rates_6cab1093_cuda_kernel_forward' for 'sm_90'
ptxas info    : Function properties for fluid_rates_6cab1093_cuda_kernel_forward
    0 bytes stack frame, 40 bytes spill stores, 44 bytes spill loads
ptxas info    : Used 64 registers, used 0 barriers, 1024 bytes smem
ptxas info    : Compiling entry function 'xsph_correction_61b327ad_cuda_kernel_forward' for 'sm_90'
ptxas info    : Function properties for xsph_correction_61b327ad_cuda_kernel_forward
    0 bytes stack frame, 0 bytes spill stores, 0 bytes spill loads
ptxas info    : Used 48 registers, used 0 barriers, 1024 bytes smem
"""


def test_ptxas_report_per_kernel():
    assert parse_ptxas(REPORT) == {
        "fluid_rates": {"registers": 64, "spill_stores": 40, "spill_loads": 44},
        "xsph_correction": {"registers": 48, "spill_stores": 0, "spill_loads": 0},
    }


@pytest.mark.parametrize("registers, expected", [(32, 1.0), (40, 0.75), (48, 0.625), (56, 0.5), (64, 0.5),
                                                 (72, 0.375), (79, 0.375), (80, 0.375), (85, 0.25), (128, 0.25)])
def test_occupancy_at_256_threads_matches_the_cuda_calculator(registers, expected):
    assert occupancy(registers, 256) == expected
