"""np = 1 and np = 2 are different realisations of one case: they agree like two seeds do."""
import json
import tomllib

import numpy as np
import pytest
import tomli_w

from post.rundir import compute
from srmgen.run import run

pytestmark = pytest.mark.liggghts      # every test here runs the LIGGGHTS binary


def _variant(repo, tmp_path, seed):
    case = tomllib.loads((repo / "decks" / "smoke.toml").read_text())
    case["seed"] = seed
    case["material"]["gradation"] = str(repo / "decks" / "gradation_jinan.toml")
    path = tmp_path / f"smoke_seed{seed}.toml"
    path.write_text(tomli_w.dumps(case))
    return path


def _final_plastic_strain(folder):
    return compute(folder)["cycles"][-1]["plastic_axial_strain"]


def test_np1_and_np2_agree_within_the_seed_spread(smoke_run, repo, tmp_path):
    replicates = [smoke_run] + [run(_variant(repo, tmp_path, seed), np=2, runs_root=tmp_path / "runs",
                                    show_progress=False, timeout_s=900) for seed in (2, 3)]
    single = run(repo / "decks" / "smoke.toml", np=1, runs_root=tmp_path / "np1", show_progress=False,
                 timeout_s=900)
    summaries = [json.loads((f / "summary.json").read_text()) for f in (*replicates, single)]
    assert all(s["status"] == "complete" for s in summaries), [s["failure"] for s in summaries]
    porosity_np2, porosity_np1 = summaries[0]["achieved_porosity"], summaries[-1]["achieved_porosity"]
    assert abs(porosity_np1 - porosity_np2) <= 0.01
    strains = np.array([_final_plastic_strain(f) for f in replicates])
    spread = strains.std(ddof=1)
    assert spread > 0                      # replicates really are different realisations
    assert abs(_final_plastic_strain(single) - strains[0]) <= 3 * spread + 1e-12
