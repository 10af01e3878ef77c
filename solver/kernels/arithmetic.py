"""Square root and division of the pair loops: the GPU's approximate instructions, exact on a CPU.

A pair loop evaluates ~81 neighbours per marker, each with a square root (the distance) and two or
three divisions. Compiled without fast math, CUDA rounds each of them correctly, which takes a
short instruction sequence with a slow path; the approximate instructions take one or two
(PTX ISA: sqrt.approx.f32 has a maximum relative error of 2^-23, div.approx.f32 of 2 ulp for
divisors of normal magnitude). Their error is of float32 round-off, unlike Warp's module-wide
``fast_math``, which also replaces pow and flushes denormals. Only the per-pair operations use
them; per-marker ones (the equation of state, Shepard's quotient) stay exact. On a CPU both are
the exact operations, so the CPU tests see the same kernels with exact arithmetic; the GPU's
difference is measured by benchmarks/first_rates.py (on an H100: smaller than what a one-ulp move
of the positions does, and 1.13x per step with the segment change of the same session,
reports/benchmarks/h100_pair_arithmetic_before_after.json).
"""

import warp as wp

wp.set_module_options({"enable_backward": False})

_SQRT_SNIPPET = """
#if defined(__CUDA_ARCH__)
    float root;
    asm("sqrt.approx.f32 %0, %1;" : "=f"(root) : "f"(x));
    return root;
#else
    return sqrtf(x);
#endif
"""


@wp.func_native(_SQRT_SNIPPET)
def pair_sqrt(x: float) -> float:
    """sqrt(x) for x >= 0: sqrt.approx.f32 on a GPU, exact on a CPU."""
    ...


@wp.func
def pair_div(a: float, b: float) -> float:
    """a / b for |b| of normal float32 magnitude: div.approx.f32 on a GPU, exact on a CPU."""
    return wp.div_approx(a, b)
