"""Hidden-effect twin experiments on the real binary.

"Measurements" are runs of decks/diagnose_smoke.toml with one effect
switched on at a value unlike its default, at another seed than the model's,
with 2 % measurement noise. The baseline model lacks the effect. diagnose
must name it first, calibrate must cut the misfit by half or more and land
within 30 % of the hidden value; for measurements of the baseline itself
(another seed, noise) diagnose must not claim an effect. About 12 minutes
on two idle cores (25 runs of 25-40 s, two at a time, and the searches).

All runs of the module share one work folder, as diagnose and calibrate
share theirs in use: the baseline replicates and candidate runs are made
once. Every run is on one rank, two at a time.
"""
import json

import pandas as pd
import pytest

from post import compare
from srmgen import calibrate, cli, diagnose, ensemble
from srmgen.spec import load_spec

pytestmark = pytest.mark.liggghts      # every test here runs the LIGGGHTS binary

CANDIDATES = ("rolling_resistance", "contact_plasticity", "rate_damping", "cohesion", "fouling_lubrication",
              "soil_softening")
# effect: (parameter, hidden value, seed of the "laboratory" specimen). Only these three of the
# candidates are resolvable at this scale (docs/diagnose.md): a hidden cohesion of 2e5 J/m^3 came
# out as weak contact plasticity, 5e5 and more make the lateral servo lose sigma3; rate damping's
# signature is at the noise floor (0.2 x and 3 x); a fouling friction loss of 0.25 was ranked first
# but explained 15 % (its axial signature changes from specimen to specimen).
HIDDEN = {
    "rolling_resistance": ("coefficient", 0.06, 101),
    "contact_plasticity": ("plasticity_depth", 0.1, 102),
    "soil_softening": ("stiffness_loss", 0.33, 103),
}
NULL_SEED = 104
NOISE = 0.02


@pytest.fixture(scope="module")
def twin(repo, tmp_path_factory):
    case = repo / "decks" / "diagnose_smoke.toml"
    spec = load_spec(case)
    work = tmp_path_factory.mktemp("diagnose")
    lab = [ensemble.Variant(f"lab-{e}", seed, (e,), {e: {p: v}}) for e, (p, v, seed) in HIDDEN.items()]
    lab.append(ensemble.Variant("lab-none", NULL_SEED))
    model = diagnose.baseline_variants(spec, diagnose.DEFAULT_REPLICATES) + [
        v for e in CANDIDATES for v in diagnose.candidate_variants(spec, e)]
    runs = ensemble.run_all(spec, lab + model, work, np=1, workers=2)
    # a candidate at an extreme design value may fail (diagnose leaves it out); the laboratory may not
    assert all(runs[v.label].ok for v in lab), {v.label: runs[v.label].reason for v in lab}
    measured = {}
    for name, (_, _, seed) in [*HIDDEN.items(), ("none", (None, None, NULL_SEED))]:
        path = work / f"measured-{name}.csv"
        compare.synthetic_measurements(runs[f"lab-{name}"].run_dir, f"lab-{name}", NOISE, seed).to_csv(path,
                                                                                                      index=False)
        measured[name] = path
    return case, work, measured


@pytest.mark.parametrize("effect", list(HIDDEN))
def test_diagnose_names_the_hidden_effect_first(twin, effect):
    case, work, measured = twin
    result = diagnose.diagnose(measured[effect], case, effects=list(CANDIDATES), work_dir=work)
    data = result.to_json()
    assert data["ranking"][0]["effect"] == effect, data["statement"]
    assert data["verdict"] == effect, data["statement"]
    assert data["ranking"][0]["explained_fraction"] >= 0.5


def test_diagnose_claims_nothing_when_nothing_is_hidden(twin):
    case, work, measured = twin
    data = diagnose.diagnose(measured["none"], case, effects=list(CANDIDATES), work_dir=work).to_json()
    assert data["verdict"] == "none", data["statement"]


@pytest.mark.parametrize("effect", list(HIDDEN))
def test_calibrate_recovers_the_hidden_value_and_halves_the_error(twin, effect):
    case, work, measured = twin
    parameter, truth, _ = HIDDEN[effect]
    result = calibrate.calibrate(measured[effect], case, effect, work_dir=work, workers=2, max_runs=5,
                                 out=work / f"calibrated-{effect}.toml")
    assert result.parameter == parameter
    assert abs(result.value / truth - 1) <= 0.30, result.to_json()
    assert result.best.error_rms <= 0.5 * result.baseline_error_rms, result.to_json()
    calibrated = load_spec(result.case_file)
    assert calibrated.effects == (effect,)
    assert calibrated.effect_parameters[effect][parameter] == pytest.approx(result.value)


def test_the_ledger_keeps_one_row_per_revision_and_the_plot_exists(twin):
    _, work, _ = twin
    ledger = pd.read_csv(work / calibrate.LEDGER_FILE)
    # three revisions (baseline, effect at default, calibrated) per calibration above
    assert len(ledger) % 3 == 0 and len(ledger) >= 3
    assert list(ledger["revision"]) == list(range(len(ledger)))
    for start in range(0, len(ledger), 3):
        rows = ledger.iloc[start:start + 3]
        assert rows["error_rms"].iloc[2] < rows["error_rms"].iloc[0]
    assert (work / calibrate.PLOT_FILE).stat().st_size > 10_000


def test_cli_diagnose_json(twin, capsys):
    case, work, measured = twin
    code = cli.main(["diagnose", str(measured["rolling_resistance"]), str(case), "--effects", ",".join(CANDIDATES),
                     "--work-dir", str(work), "--json"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert {"ranking", "verdict"} <= set(data)
    assert all({"effect", "explained_fraction"} <= set(row) for row in data["ranking"])
    assert data["verdict"] == "rolling_resistance"


def test_cli_refuses_unknown_candidates_before_running(twin, capsys, tmp_path):
    case, _, measured = twin
    code = cli.main(["diagnose", str(measured["none"]), str(case), "--effects", "gravity_waves",
                     "--work-dir", str(tmp_path / "w")])
    assert code == 2
    assert "--effects" in capsys.readouterr().err
    assert not (tmp_path / "w").exists()
