"""benchmarks/kernel_profile.py's summary of recorded GPU activities (the recording itself needs CUDA)."""

import sys
from pathlib import Path
from types import SimpleNamespace

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import kernel_profile  # noqa: E402


def test_activities_are_summed_per_name_and_step_largest_first():
    recorded = [SimpleNamespace(name=n, elapsed=ms) for n, ms in
                [("forward kernel fluid_rates", 2.0), ("memcpy DtoD", 0.1), ("forward kernel fluid_rates", 2.5),
                 ("forward kernel xsph_correction", 1.0), ("memcpy DtoD", 0.3), ("forward kernel xsph_correction", 1.1)]]
    rows = kernel_profile.activity_table(recorded, steps=2)
    assert [r["activity"] for r in rows] == ["forward kernel fluid_rates", "forward kernel xsph_correction", "memcpy DtoD"]
    assert rows[0]["ms_per_step"] == 2.25 and rows[0]["calls_per_step"] == 1.0
    assert abs(rows[2]["ms_per_step"] - 0.2) < 1e-12
    assert abs(sum(r["share"] for r in rows) - 1.0) < 1e-12
    assert abs(rows[1]["share"] - 2.1 / 7.0) < 1e-12


def test_a_cpu_device_is_refused_rather_than_profiled_as_empty():
    assert kernel_profile.main(["--device", "cpu"]) == 2
