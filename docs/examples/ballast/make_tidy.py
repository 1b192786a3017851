"""Convert the Tennakoon & Indraratna (2014) digitised curves to srmgen's tidy schema.

Run from the repository root: python docs/examples/ballast/make_tidy.py
Writes decks/measurements/tennakoon2014_ballast.csv. Test conditions are the
ones the data's source repository encodes (sigma3 = 10 kPa, q = 230 kPa,
20 Hz, all unverified); the specimen is the 300 mm x 600 mm cylinder of the
large-scale cyclic triaxial apparatus used for those tests.
"""
from pathlib import Path

import pandas as pd

SOURCE = Path("tests") / "data" / "tennakoon2014_fouled_ballast_cyclic.csv"   # copy of shared/measurements/
TARGET = Path("decks") / "measurements" / "tennakoon2014_ballast.csv"

raw = pd.read_csv(SOURCE)
tidy = pd.DataFrame({
    "series_id": "VCI" + raw["VCI_percent"].astype(str),
    "quantity": raw["quantity"].map({"axial": "plastic_axial_strain", "volumetric": "volumetric_strain"}),
    "cycle": raw["N_cycles"].round(3),
    "value": raw["strain_as_stored"].round(6),
    "unit": "fraction",
    "uncertainty": "",
    "frequency_hz": 20.0,
    "sigma3_kpa": 10.0,
    "sigma1_min_kpa": "",
    "sigma1_max_kpa": 240.0,
    "mode": "",
    "rock_content_percent": "",
    "n0": "",
    "diameter_mm": 300.0,
    "height_mm": 600.0,
})
TARGET.parent.mkdir(parents=True, exist_ok=True)
with TARGET.open("w") as handle:
    handle.write("# Tennakoon & Indraratna (2014), clay-fouled ballast, digitised by a third party; see\n"
                 "# tests/data/tennakoon2014_fouled_ballast_cyclic.README.txt for provenance.\n")
    tidy.to_csv(handle, index=False)
print(f"wrote {TARGET} ({len(tidy)} rows)")
