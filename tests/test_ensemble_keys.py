"""Run folders of an ensemble are named by what decides the run: spec, generated deck, ranks."""
import copy

from srmgen import ensemble
from srmgen.spec import load_spec


def test_the_key_follows_the_spec_the_deck_and_the_ranks(repo):
    spec = load_spec(repo / "decks" / "diagnose_smoke.toml")
    data = ensemble.case_data(spec, ensemble.Variant("a", spec.seed))
    key = ensemble.run_key(data, 1)
    assert ensemble.run_key(copy.deepcopy(data), 1) == key          # stable: a rerun finds its folder
    assert ensemble.run_key(data, 2) != key                         # np = 2 is another realisation
    other_seed = ensemble.case_data(spec, ensemble.Variant("a", spec.seed + 1))
    assert ensemble.run_key(other_seed, 1) != key
    softer = ensemble.case_data(spec, ensemble.Variant("a", spec.seed, ("soil_softening",),
                                                       {"soil_softening": {"stiffness_loss": 0.2}}))
    assert ensemble.run_key(softer, 1) != key
