"""The sentence `srmgen diagnose` ends with, from a weighing whose posteriors are set by hand."""
import numpy as np
import pytest

from post.attribution import Attribution, Candidate, ModelFit, Points, Tempering
from srmgen.diagnose import Diagnosis, Evidence


def diagnosis(none_posterior: float, presences: dict) -> Diagnosis:
    pts = Points(np.array(["s"] * 4), np.array(["porosity"] * 4), np.arange(1.0, 5.0), np.zeros(4), np.zeros(4))
    evidence = Evidence(pts, np.zeros((4, 4)), (1, 2, 3, 4), np.full(4, 0.01), {}, 0)
    ranking = tuple(Candidate(e, "x", 1.0, 0.5, 3.0, 5.0, True, (0.0, 1.0), p, True)
                    for e, p in sorted(presences.items(), key=lambda kv: -kv[1]))
    models = (ModelFit((), (), 0.0, 0.0, 0.4, none_posterior),
              *(ModelFit((e,), (1.0,), 0.0, 0.0, 0.1, p) for e, p in presences.items()))
    models = tuple(sorted(models, key=lambda m: m.posterior, reverse=True))
    a = Attribution(ranking, models, 10.0, 4, Tempering(1.0, 1.0, 1.0, ()), 0.1)
    return Diagnosis(a, evidence, {}, tuple(presences), ())


@pytest.mark.parametrize("none_posterior, undecided", [(0.11, True), (0.49, True), (0.5, False), (0.9, False)])
def test_undecided_when_neither_the_baseline_nor_an_effect_is_probable(none_posterior, undecided):
    rest = 1.0 - none_posterior
    presences = {"cohesion": 0.45 * rest, "soil_softening": 0.35 * rest, "rolling_resistance": 0.15 * rest,
                 "fouling_lubrication": 0.05 * rest}
    d = diagnosis(none_posterior, presences)
    text = d.statement()
    assert d.verdict == "none" and "No effect is established as missing" in text
    assert ("Undecided" in text) is undecided
    if undecided:                                   # the three most probable, in order, with their percentages
        names = [text.index(f"{e} {100 * p:.0f} %") for e, p in list(presences.items())[:3]]
        assert names == sorted(names) and "fouling_lubrication" not in text.split("Undecided")[1].split(";")[0]


def test_a_claim_is_not_called_undecided():
    d = diagnosis(0.05, {"cohesion": 0.9, "soil_softening": 0.05})
    assert d.verdict == "cohesion" and "Undecided" not in d.statement()
