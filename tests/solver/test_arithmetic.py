"""The pair loops' square root and division (kernels.arithmetic): exact on a CPU, within the PTX
bounds of the approximate instructions on a GPU (sqrt.approx.f32: 2^-23 relative; div.approx.f32:
2 ulp), over the magnitudes the pair loops see in SI units."""

import numpy as np
import warp as wp

from solver.kernels.arithmetic import pair_div, pair_sqrt


@wp.kernel
def _evaluate(a: wp.array(dtype=float), b: wp.array(dtype=float), root: wp.array(dtype=float),
              quotient: wp.array(dtype=float)):
    i = wp.tid()
    root[i] = pair_sqrt(a[i])
    quotient[i] = pair_div(a[i], b[i])


def test_pair_sqrt_and_div_match_the_exact_operations(device):
    rng = np.random.default_rng(3)
    # squared separations (1e-12 to 1e-6 m^2), masses and kernel products (1e-12 to 1e12) over
    # densities and denominators (1e-6 to 1e4)
    a = (10.0 ** rng.uniform(-12, 12, 4096)).astype(np.float32)
    b = (10.0 ** rng.uniform(-6, 4, 4096)).astype(np.float32)
    a[:3] = [0.0, 1.0, 4.0]
    arrays = [wp.array(a, dtype=float, device=device), wp.array(b, dtype=float, device=device),
              wp.zeros(len(a), dtype=float, device=device), wp.zeros(len(a), dtype=float, device=device)]
    wp.launch(_evaluate, dim=len(a), inputs=arrays, device=device)
    root, quotient = arrays[2].numpy(), arrays[3].numpy()
    exact_root, exact_quotient = np.sqrt(a), a / b
    assert root[:3].tolist() == [0.0, 1.0, 2.0]
    if wp.get_device(device).is_cpu:
        np.testing.assert_array_equal(root, exact_root)
        np.testing.assert_array_equal(quotient, exact_quotient)
    else:
        ulp = np.finfo(np.float32).eps
        np.testing.assert_allclose(root, exact_root, rtol=2 * ulp)
        np.testing.assert_allclose(quotient, exact_quotient, rtol=4 * ulp)
