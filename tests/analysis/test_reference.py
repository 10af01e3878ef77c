"""Shipped reference data: provenance on every row, the paper's numbers as printed; user CSVs validated."""

import numpy as np
import pytest

from analysis import load_reference, shipped_references
from analysis.reference import lift_zero_crossing

SHIPPED = {"inner_annulus_onset", "matas_2004_fig14_lift_rc30", "pan_glowinski_2002_cylinder_trajectory",
           "paper_table2_cylinder_equilibrium", "paper_table4_interparticle_distance", "segre_silberberg_equilibrium"}


def test_every_shipped_set_loads_with_provenance():
    assert set(shipped_references()) == SHIPPED
    for name in SHIPPED:
        reference = load_reference(name)
        for column in ("source", "figure_or_table", "digitised_how"):
            assert (reference.table[column].str.len() > 0).all(), (name, column)


def test_paper_tables_are_as_printed():
    table2 = load_reference("paper_table2_cylinder_equilibrium").table
    assert table2["y_over_w"].tolist() == [0.2745, 0.2732, 0.2785, 0.7215]
    assert table2["reynolds_number"].tolist() == [101.84, 102.24, 102.0, 102.0]
    table4 = load_reference("paper_table4_interparticle_distance").table
    assert table4["distance_ratio"].tolist() == [2.50, 2.93, 3.64, 4.28, 5.71, 7.14, 10.00, 12.86, 14.29]
    assert table4["r_over_R"].tolist() == [0.62, 0.60, 0.58, 0.56, 0.54, 0.52, 0.51, 0.52, 0.52]
    onset = load_reference("inner_annulus_onset").table
    assert onset["reynolds_number"].tolist() == [650, 772, 1127]
    segre = load_reference("segre_silberberg_equilibrium").table.iloc[0]
    assert (segre["r_over_R"], segre["reynolds_number_min"], segre["reynolds_number_max"]) == (0.6, 2, 700)


def test_copied_tables_match_the_project_files():
    lift = load_reference("matas_2004_fig14_lift_rc30")
    assert lift_zero_crossing(lift) == pytest.approx(0.675, abs=1e-12)
    assert len(lift.table) == 19
    trajectory = load_reference("pan_glowinski_2002_cylinder_trajectory").table
    assert trajectory["y_over_w"].iloc[0] == 0.4 and trajectory["y_over_w"].iloc[-1] == pytest.approx(0.2723061)
    assert np.all(np.diff(trajectory["travel_over_w"]) > 0)


def write(tmp_path, text, name="user.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_user_distribution_loads(tmp_path):
    path = write(tmp_path, "# digitised by hand\n"
                 "kind,label,L,r_over_R,density,normalisation,source,figure_or_table,digitised_how\n"
                 "distribution,S&S,0.69,0.1,0.2,area_density,Segre & Silberberg 1962,Fig. 5,WebPlotDigitizer\n"
                 "distribution,S&S,0.69,0.6,2.0,area_density,Segre & Silberberg 1962,Fig. 5,WebPlotDigitizer\n")
    reference = load_reference(path)
    assert reference.kind == "distribution" and reference.lateral == "r_over_R" and reference.name == "user"


@pytest.mark.parametrize("text, message", [
    ("kind,label,r_over_R,source,figure_or_table\nequilibrium,x,0.6,s,f\n", "digitised_how"),
    ("kind,label,r_over_R,source,figure_or_table,digitised_how\nequilibrium,x,0.6,,f,d\n", "data row 1: column 'source'"),
    ("kind,label,r_over_R,source,figure_or_table,digitised_how\nequilibrum,x,0.6,s,f,d\n", "column 'kind'"),
    ("kind,label,r_over_R,source,figure_or_table,digitised_how\nequilibrium,x,abc,s,f,d\n", "must be a number"),
    ("kind,label,source,figure_or_table,digitised_how\nequilibrium,x,s,f,d\n", "exactly one of the columns"),
    ("kind,label,r_over_R,wobble,source,figure_or_table,digitised_how\nequilibrium,x,0.6,1,s,f,d\n", "unknown columns"),
    ("kind,label,L,r_over_R,density,normalisation,source,figure_or_table,digitised_how\n"
     "distribution,x,0.1,0.5,1,counts,s,f,d\n", "normalisation"),
])
def test_bad_csvs_name_file_and_rule(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(ValueError, match=message) as error:
        load_reference(path)
    assert str(path) in str(error.value)


def test_unknown_name_lists_the_shipped_sets():
    with pytest.raises(FileNotFoundError, match="segre_silberberg_equilibrium"):
        load_reference("no_such_set")
