from pathlib import Path

import pandas as pd
import pytest

from post import measurements
from srmgen.errors import InputError

REPO = Path(__file__).resolve().parent.parent
GOOD = """series_id,quantity,cycle,value,unit,uncertainty,frequency_hz,sigma3_kpa
A,plastic_axial_strain,1,0.5,percent,0.1,5,200
A,plastic_axial_strain,10,1.5,percent,,5,200
B,porosity,1,0.35,fraction,,10,200
"""


def write(tmp_path, text):
    path = tmp_path / "m.csv"
    path.write_text(text)
    return path


def test_good_file_is_converted_to_fractions(tmp_path):
    table = measurements.load(write(tmp_path, GOOD))
    a = table[table.series_id == "A"]
    assert a["value"].tolist() == pytest.approx([0.005, 0.015])
    assert a["uncertainty"].iloc[0] == pytest.approx(0.001) and pd.isna(a["uncertainty"].iloc[1])
    assert set(table["unit"]) == {"fraction"}
    cond = measurements.conditions(table)
    assert cond.loc["B", "frequency_hz"] == 10


def test_shared_ballast_data_loads(repo):
    table = measurements.load(repo / "decks" / "measurements" / "tennakoon2014_ballast.csv")
    raw = pd.read_csv(repo / "tests" / "data" / "tennakoon2014_fouled_ballast_cyclic.csv")
    assert len(table) == len(raw)
    assert sorted(table.series_id.unique()) == sorted(f"VCI{v}" for v in raw.VCI_percent.unique())
    axial0 = table[(table.series_id == "VCI0") & (table.quantity == "plastic_axial_strain")]
    assert axial0["value"].iloc[-1] > 3 * axial0["value"].iloc[0]


@pytest.mark.parametrize("edit, field", [
    (lambda t: t.replace("series_id,", "series,"), "series_id"),
    (lambda t: t.replace("porosity,1,", "density,1,"), "quantity"),
    (lambda t: t.replace("percent,0.1", "inch,0.1"), "unit"),
    (lambda t: t.replace("A,plastic_axial_strain,10,", "A,plastic_axial_strain,-10,"), "cycle"),
    (lambda t: t.replace("1.5,percent", "lots,percent"), "value"),
    (lambda t: t.replace("0.1,5,200", "-0.1,5,200"), "uncertainty"),
    (lambda t: t.replace("percent,,5,200", "percent,,6,200"), "frequency_hz"),
    (lambda t: t.replace("B,porosity,1,0.35,fraction,,10,", "A,plastic_axial_strain,1,0.35,fraction,,5,"), "cycle"),
    (lambda t: t.replace("sigma3_kpa", "sigma3_kpa,colour").replace("200\n", "200,red\n"), "colour"),
])
def test_bad_files_name_the_column(tmp_path, edit, field):
    with pytest.raises(InputError) as info:
        measurements.load(write(tmp_path, edit(GOOD)))
    assert field in info.value.field and info.value.allowed


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        measurements.load(tmp_path / "none.csv")
