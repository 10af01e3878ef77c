"""Registers, spills and occupancy of the solver's CUDA kernels, without a GPU.

Warp's NVRTC compiles the kernel modules to PTX for a given architecture ahead of time; ptxas
(pip install nvidia-cuda-nvcc, the CUDA 13 build that reads Warp 1.19's PTX) assembles it and
reports each kernel's registers and spill traffic; the occupancy follows from the register file
(Hopper: 64 Ki registers and at most 64 warps per SM, registers allocated per warp in units of 256).
A static guide to where a register cap could pay (a cap's runtime effect is measured on the GPU,
gpu_before_after.sh); it prints a table and can write JSON.

    python benchmarks/kernel_registers.py --ptxas /path/to/cu13/bin/ptxas
    python benchmarks/kernel_registers.py --ptxas ptxas --block-dim 256 --out registers.json
"""

from __future__ import annotations

import argparse
import importlib
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path


#: Hopper (sm_90) per-SM limits.
REGISTERS_PER_SM = 65536
WARPS_PER_SM = 64
BLOCKS_PER_SM = 32
REGISTER_UNIT = 256  # registers are allocated per warp in multiples of this

_ENTRY = re.compile(r"Compiling entry function '(\w+?)_[0-9a-f]+_cuda_kernel_forward'")
_SPILL = re.compile(r"(\d+) bytes spill stores, (\d+) bytes spill loads")
_USED = re.compile(r"Used (\d+) registers")


def parse_ptxas(report: str) -> dict[str, dict[str, int]]:
    """Per kernel, from the text of ``ptxas -v``: registers, spill_stores and spill_loads [bytes]."""
    kernels: dict[str, dict[str, int]] = {}
    name = None
    for line in report.splitlines():
        if m := _ENTRY.search(line):
            name = m.group(1)
            kernels[name] = {"registers": 0, "spill_stores": 0, "spill_loads": 0}
        elif name and (m := _SPILL.search(line)):
            kernels[name].update(spill_stores=int(m.group(1)), spill_loads=int(m.group(2)))
        elif name and (m := _USED.search(line)):
            kernels[name]["registers"] = int(m.group(1))
    return kernels


def occupancy(registers: int, block_dim: int) -> float:
    """Fraction of an SM's warp slots that blocks of ``block_dim`` threads using ``registers``
    registers each can fill (registers the only limit besides the warp and block counts)."""
    warps_per_block = -(-block_dim // 32)
    per_warp = -(-registers * 32 // REGISTER_UNIT) * REGISTER_UNIT
    blocks = min(BLOCKS_PER_SM, WARPS_PER_SM // warps_per_block,
                 (REGISTERS_PER_SM // per_warp) // warps_per_block if per_warp else BLOCKS_PER_SM)
    return blocks * warps_per_block / WARPS_PER_SM


def kernel_registers(ptxas: str, arch: int = 90) -> dict[str, dict[str, int]]:
    """Compiles the solver's kernel modules for ``arch`` and returns ptxas's report per kernel."""
    import warp as wp

    from solver.kernels import KERNEL_MODULES

    wp.init()
    kernels = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in KERNEL_MODULES:
            for ptx in wp.compile_aot_module(importlib.import_module(name), arch=arch, module_dir=tmp, use_ptx=True):
                clean = Path(tmp) / "clean.ptx"  # NVRTC's PTX ends in a NUL that ptxas rejects
                clean.write_bytes(ptx.read_bytes().rstrip(b"\0"))
                done = subprocess.run([ptxas, f"-arch=sm_{arch}", "-v", str(clean), "-o", str(Path(tmp) / "out.cubin")],
                                      capture_output=True, text=True, check=True)
                kernels.update(parse_ptxas(done.stdout + done.stderr))
    return kernels


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ptxas", required=True, help="ptxas of CUDA 13 (pip install nvidia-cuda-nvcc)")
    parser.add_argument("--arch", type=int, default=90)
    parser.add_argument("--block-dim", type=int, default=256, help="threads per block (Warp's default 256)")
    parser.add_argument("--out", default=None, help="JSON file for the table")
    args = parser.parse_args(argv)
    kernels = kernel_registers(args.ptxas, args.arch)
    for name, k in sorted(kernels.items()):
        k["occupancy"] = occupancy(k["registers"], args.block_dim)
        print(f"{name:<28} {k['registers']:4d} registers  spills {k['spill_stores']:4d} B stored "
              f"{k['spill_loads']:4d} B loaded  occupancy {k['occupancy']:.1%} at {args.block_dim} threads a block")
    if args.out:
        Path(args.out).write_text(json.dumps({"arch": args.arch, "block_dim": args.block_dim, "kernels": kernels},
                                             indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
