"""analysis and reports import neither the solver (nor Warp) nor the heavy libraries they use only inside functions."""

import subprocess
import sys


def test_importing_analysis_and_reports_stays_light():
    code = ("import sys, analysis, reports; "
            "print(sorted(m for m in ('solver', 'warp', 'matplotlib', 'dask', 'netCDF4', 'scipy.stats') if m in sys.modules))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert loaded == "[]"
