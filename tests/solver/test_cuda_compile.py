"""The solver's kernels as CUDA code, compiled here without a GPU (Warp's NVRTC, ahead of time, for
the H100's sm_90): code that only a GPU build sees (kernels.arithmetic's inline PTX, kernels.loads'
float4 loads) must compile, the pair loops must take their square roots and divisions from the
approximate instructions, and read the packed marker records in 16-byte loads."""

import importlib
import re

import pytest
import warp as wp

from solver.kernels import KERNEL_MODULES


def _entries(ptx: str) -> dict[str, str]:
    """PTX text of each kernel entry, by kernel name."""
    parts = re.split(r"\.visible \.entry (\w+?)_[0-9a-f]+_cuda_kernel_forward", ptx)
    return dict(zip(parts[1::2], parts[2::2]))


@pytest.fixture(scope="module")
def ptx(tmp_path_factory) -> dict[str, str]:
    out = tmp_path_factory.mktemp("aot")
    wp.init()
    entries = {}
    for name in KERNEL_MODULES:
        paths = wp.compile_aot_module(importlib.import_module(name), arch=90, module_dir=out, use_ptx=True)
        for path in paths:
            entries.update(_entries(path.read_text(errors="replace")))
    return entries


def test_every_kernel_module_compiles_for_sm90(ptx):
    for kernel in ("fluid_rates", "xsph_correction", "shepard_density", "extrapolate_boundary", "compute_cell_keys",
                   "bce_fluid_forces", "marker_lubrication", "sphere_lubrication", "add_fluid_momentum",
                   "update_drive", "sum_slots"):
        assert kernel in ptx, f"{kernel} missing from the compiled PTX ({sorted(ptx)})"


@pytest.mark.parametrize("kernel, instructions", [
    ("fluid_rates", ("sqrt.approx.f32", "div.approx.f32")),
    ("xsph_correction", ("sqrt.approx.f32", "div.approx.f32")),
    ("shepard_density", ("sqrt.approx.f32", "div.approx.f32")),
    ("extrapolate_boundary", ("sqrt.approx.f32",)),
    ("bce_fluid_forces", ("sqrt.approx.f32", "div.approx.f32")),
])
def test_pair_loops_use_the_approximate_instructions(ptx, kernel, instructions):
    for instruction in instructions:
        assert instruction in ptx[kernel], f"{kernel} has no {instruction}"


@pytest.mark.parametrize("kernel", ["fluid_rates", "xsph_correction", "shepard_density", "extrapolate_boundary"])
def test_pair_loops_read_packed_records_in_16_byte_loads(ptx, kernel):
    """Each candidate's position and mass come in one ld.global.nc.v4.f32 (kernels.loads): the
    loops hold vector loads, and no scalar float load is left in XSPH and Shepard's loops, which
    read nothing but packed records."""
    assert "ld.global.nc.v4.f32" in ptx[kernel], f"{kernel} has no 16-byte loads"
    if kernel in ("xsph_correction", "shepard_density"):
        assert not re.search(r"ld\.global(\.nc)?\.f32", ptx[kernel]), f"{kernel} still loads single floats"
