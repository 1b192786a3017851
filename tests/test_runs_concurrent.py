"""Many processes generating into one runs/ at once: every folder is its own, none lost."""
import json
from concurrent.futures import ProcessPoolExecutor

from srmgen.generate import generate


def _generate(args):
    case, root = args
    return str(generate(case, runs_root=root))


def test_concurrent_generations_into_one_runs_folder_do_not_collide(repo, tmp_path):
    root = tmp_path / "runs"
    jobs = [(repo / "decks" / "smoke.toml", root)] * 12
    with ProcessPoolExecutor(max_workers=6) as pool:
        folders = list(pool.map(_generate, jobs))
    assert len(set(folders)) == len(folders) == 12
    made = sorted(p for p in root.iterdir())
    assert [str(p) for p in made] == sorted(folders)          # no partial or stray folder left beside them
    for folder in made:
        assert json.loads((folder / "status.json").read_text())["status"] == "generated"
        assert (folder / "in.triaxial").is_file()
