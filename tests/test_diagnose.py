"""Hidden-effect twin experiments on the real binary.

"Measurements" are runs of decks/diagnose_smoke.toml (the diagnosis
specimen, 400 particles in the cylinder cell, three cycles) with one effect
switched on at a strength between the diagnosis' design values, on a
specimen seed the model never runs, with 2 % measurement noise. The
baseline model lacks the effect. diagnose must name it as the verdict (at
the edge of what the runs resolve: name it or say none, never another effect),
calibrate must cut the misfit by half or more and land near the hidden
value; for measurements of the baseline itself (another seed, noise)
diagnose must not claim an effect. Of the four candidates, rate damping
leaves no signature above the noise at this scale: a verdict for it would
be a confident wrong answer.

All runs of the module share one work folder, as diagnose and calibrate
share theirs in use: the baseline replicates and candidate runs are made
once. Every run is on one rank, two at a time (about 35 runs of 18-22 s on
an idle core, the case at the criterion's own time step). The periodic cell is cheaper per cycle but lost 2 of 9
specimens at 10 cycles (docs/periodic.md), which a test of the diagnosis
cannot afford.
"""
import json

import pandas as pd
import pytest

from post import simulated
from srmgen import calibrate, cli, diagnose, ensemble
from srmgen.spec import load_spec

pytestmark = pytest.mark.liggghts      # every test here runs the LIGGGHTS binary

CANDIDATES = ("rolling_resistance", "contact_plasticity", "soil_softening", "rate_damping")
# name: (effect, parameter, hidden value, seed of the "laboratory" specimen): two specimens per
# effect, the values between the design values (rolling resistance 0.05/0.1/0.55, plasticity
# depth 0.01/0.05/0.16, stiffness loss 0.125/0.25/0.425), the seeds none of the baseline's.
HIDDEN = {
    "rolling_resistance_strong": ("rolling_resistance", "coefficient", 0.3, 105),
    "contact_plasticity": ("contact_plasticity", "plasticity_depth", 0.1, 102),
    "contact_plasticity_2": ("contact_plasticity", "plasticity_depth", 0.12, 106),
    "soil_softening": ("soil_softening", "stiffness_loss", 0.33, 103),
}
# at the edge of what 2 % noise on 12 points resolves: a rolling resistance just above its lowest
# design value (found at 99 % on the specimen of the margin-2 step, 68 % on today's: the diagnosis
# calls it unresolvable there), a softening below the tests' other one
WEAK = {
    "rolling_resistance": ("rolling_resistance", "coefficient", 0.06, 101),
    "soil_softening_weak": ("soil_softening", "stiffness_loss", 0.2, 107),
}
NULL_SEED = 104
NOISE = 0.02


@pytest.fixture(scope="module")
def twin(repo, tmp_path_factory):
    case = repo / "decks" / "diagnose_smoke.toml"
    spec = load_spec(case)
    work = tmp_path_factory.mktemp("diagnose")
    lab = [ensemble.Variant(f"lab-{name}", seed, (e,), {e: {p: v}})
           for name, (e, p, v, seed) in {**HIDDEN, **WEAK}.items()]
    lab.append(ensemble.Variant("lab-none", NULL_SEED))
    base = diagnose.baseline_variants(spec, diagnose.DEFAULT_REPLICATES)
    seeds = [v.seed for v in base[:diagnose.SIGNATURE_SEEDS]]
    model = base + [v for e in CANDIDATES for v in diagnose.candidate_variants(spec, e, seeds)]
    assert not {v.seed for v in lab} & {v.seed for v in model}
    runs = ensemble.run_all(spec, lab + model, work, np=1, workers=2)
    # a candidate at an extreme design value may fail (diagnose leaves it out); the laboratory may not
    assert all(runs[v.label].ok for v in lab), {v.label: runs[v.label].reason for v in lab}
    measured = {}
    for v in lab:
        path = work / f"measured-{v.label}.csv"
        simulated.synthetic_measurements(runs[v.label].run_dir, v.label, NOISE, v.seed).to_csv(path, index=False)
        measured[v.label.removeprefix("lab-")] = path
    return case, work, measured


@pytest.mark.parametrize("name", list(HIDDEN))
def test_diagnose_names_the_hidden_effect(twin, name):
    case, work, measured = twin
    effect, _, truth, _ = HIDDEN[name]
    data = diagnose.diagnose(measured[name], case, effects=list(CANDIDATES), work_dir=work).to_json()
    assert data["verdict"] == effect, data["statement"]
    assert data["confidence"] >= 0.75
    top = data["ranking"][0]
    # first, its evidence alone beats the baseline's, and it removes part of the residual (a contact
    # plasticity's size varies from specimen to specimen: 36 % to 93 % of the residual explained)
    assert top["effect"] == effect and top["significant"] and top["explained_fraction"] > 0.2, data["statement"]
    # its most likely strength within a factor 2.5 of the truth
    assert 0.4 * truth <= top["value"] <= 2.5 * truth, top


@pytest.mark.parametrize("name", list(WEAK))
def test_a_weak_effect_is_missed_rather_than_mistaken(twin, name):
    """Right or "none", never another effect: the weak effect leads the ranking and nothing else
    is probably present."""
    case, work, measured = twin
    effect = WEAK[name][0]
    data = diagnose.diagnose(measured[name], case, effects=list(CANDIDATES), work_dir=work).to_json()
    assert data["verdict"] in (effect, "none"), data["statement"]
    assert data["ranking"][0]["effect"] == effect
    assert all(row["confidence"] < 0.5 for row in data["ranking"][1:]), data["ranking"]


def test_diagnose_claims_nothing_when_nothing_is_hidden(twin):
    case, work, measured = twin
    data = diagnose.diagnose(measured["none"], case, effects=list(CANDIDATES), work_dir=work).to_json()
    assert data["verdict"] == "none", data["statement"]
    assert data["verdicts"] == []


@pytest.mark.parametrize("name", ["rolling_resistance", "soil_softening"])
def test_calibrate_recovers_the_hidden_value_and_halves_the_error(twin, name):
    case, work, measured = twin
    effect, parameter, truth, _ = {**HIDDEN, **WEAK}[name]
    result = calibrate.calibrate(measured[name], case, effect, work_dir=work, workers=2, max_runs=5,
                                 out=work / f"calibrated-{name}.toml")
    assert result.parameter == parameter
    assert abs(result.value / truth - 1) <= 0.35, result.to_json()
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
    code = cli.main(["diagnose", str(measured["soil_softening"]), str(case), "--effects", ",".join(CANDIDATES),
                     "--work-dir", str(work), "--json"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert {"ranking", "verdict", "confidence", "models", "phi"} <= set(data)
    assert all({"effect", "explained_fraction"} <= set(row) for row in data["ranking"])
    assert data["verdict"] == "soil_softening"
    assert abs(sum(m["posterior"] for m in data["models"]) - 1) < 1e-9


def test_cli_refuses_unknown_candidates_before_running(twin, capsys, tmp_path):
    case, _, measured = twin
    code = cli.main(["diagnose", str(measured["none"]), str(case), "--effects", "gravity_waves",
                     "--work-dir", str(tmp_path / "w")])
    assert code == 2
    assert "--effects" in capsys.readouterr().err
    assert not (tmp_path / "w").exists()
