"""The [analysis] table: defaults when absent, errors naming the key and the rule."""

import pytest

from analysis import settings_from_table


def test_defaults():
    settings = settings_from_table(None)
    assert (settings.bins, settings.confidence, settings.bootstrap_method, settings.resamples,
            settings.equilibrium_window, settings.lift_window) == (20, 0.95, "bca", 2000, 0.25, 0.5)
    assert settings.sections is None and settings.figures is None and settings.reference == ()


def test_values_are_read():
    settings = settings_from_table({"sections": [0, 0.69], "bins": 30, "bootstrap_method": "percentile",
                                    "figures": ["distributions"], "parameter": "base.reynolds",
                                    "reference": ["segre_silberberg_equilibrium"]})
    assert settings.sections == (0.0, 0.69) and settings.bins == 30 and settings.figures == ("distributions",)


@pytest.mark.parametrize("table, message", [
    ({"bins": 1}, "analysis.bins"), ({"confidence": 1.5}, "analysis.confidence"),
    ({"bootstrap_method": "basic"}, "bootstrap_method"), ({"resamples": 10}, "resamples"),
    ({"sections": [-1]}, "analysis.sections"), ({"figures": ["pie"]}, "analysis.figures"),
    ({"equilibrium_window": 0}, "equilibrium_window"), ({"lift_window": 1.5}, "lift_window"),
    ({"colour": "red"}, "unknown key"),
])
def test_errors_name_the_key(table, message):
    with pytest.raises(ValueError, match=message):
        settings_from_table(table)
