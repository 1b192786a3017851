"""The layers of docs/architecture.md, checked on the source: no module imports a layer above its own.

Imports are read from the syntax tree (top level and inside functions alike), so a lazy import
that reaches up the chain is caught too.
"""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: Layer of each module (a package's modules share its entry unless listed).
#: The effects package's registry (names, parameters, hooks: what a case may say) is part of the
#: contract; each effect module changes the model.
EFFECT_MODULES = [f"srmgen.effects.{p.stem}" for p in sorted((ROOT / "srmgen" / "effects").glob("*.py"))
                  if not p.stem.startswith("_")]
LAYERS = {
    0: ["srmgen.errors", "srmgen.inputfiles", "srmgen.progress", "srmgen.resources", "srmgen.extras", "srmgen.templating", "srmgen.gradation", "srmgen.roller",
        "srmgen.spec", "srmgen.runfolder", "srmgen.effects"],
    1: ["srmgen.contact", "srmgen.porosity", "srmgen.specimen", "srmgen.timestep", "srmgen.walls",
        "srmgen.spherefill", "srmgen.lumpysoil", "srmgen.multisphere", "srmgen.shapes", "srmgen.particlekinds",
        "srmgen.deckinputs", "srmgen.deckplan", "srmgen.deck", "srmgen.contactcheck", "srmgen.example", "srmgen.periodic",
        *EFFECT_MODULES, "srmgen.resolve",
        "srmgen.liggghts", "srmgen.capacity", "srmgen.densityscale"],
    2: ["srmgen.generate", "srmgen.assess", "srmgen.run", "srmgen.doctor", "srmgen.diff"],
    3: ["post", "srmgen.results"],
    4: ["srmgen.ensemble", "srmgen.seeds", "srmgen.sweep", "srmgen.reproduce", "srmgen.diagnose", "srmgen.calibrate",
        "srmgen.loop"],
    5: ["srmgen.cli", "srmgen.demo", "srmgen.__init__", "srmgen.__main__"],
}
#: post sits above generation in the data flow, but reads runs only through the run-folder contract.
POST_MAY_IMPORT = {"srmgen.errors", "srmgen.extras", "srmgen.inputfiles", "srmgen.runfolder"}


def layer_of(module: str) -> int | None:
    best, found = -1, None
    for layer, names in LAYERS.items():
        for name in names:
            if (module == name or module.startswith(name + ".")) and len(name) > best:
                best, found = len(name), layer
    return found


def modules():
    for package in ("srmgen", "post"):
        for path in sorted((ROOT / package).rglob("*.py")):
            yield ".".join(path.relative_to(ROOT).with_suffix("").parts), path


def imports(name: str, path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    package = name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            # the imported names: submodules, or attributes whose module is the longest known prefix
            found.update(f"{base}.{alias.name}" for alias in node.names)
    return {m for m in found if m.split(".")[0] in ("srmgen", "post")}


ALL = list(modules())


def test_every_module_has_a_layer():
    assert [name for name, _ in ALL if layer_of(name) is None] == []


@pytest.mark.parametrize("name, path", ALL, ids=[name for name, _ in ALL])
def test_no_module_imports_a_layer_above_its_own(name, path):
    own = layer_of(name)
    up = sorted(m for m in imports(name, path) if (layer_of(m) or 0) > own)
    assert up == [], f"{name} (layer {own}) imports {up}"


@pytest.mark.parametrize("name, path", [(n, p) for n, p in ALL if n.startswith("post")],
                         ids=[n for n, _ in ALL if n.startswith("post")])
def test_analysis_reads_runs_only_through_the_run_folder_contract(name, path):
    reached = {m for m in imports(name, path) if m.startswith("srmgen")}
    outside = sorted(m for m in reached if not any(m == a or m.startswith(a + ".") for a in POST_MAY_IMPORT))
    assert outside == [], f"{name} imports {outside}"
