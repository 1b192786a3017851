#!/usr/bin/env bash
# Remake the committed reference run folders (runs/reference/NAME) after a deliberate
# change of the generated decks: run decks/NAME.toml on the ranks the reference was made
# with, post-process it, and keep the files runs/reference/README.md lists.
# Usage: ./scripts/remake-references.sh [NAME ...]   (default: every reference)
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
names=("$@")
[ ${#names[@]} -gt 0 ] || names=($(ls runs/reference | grep -v README))
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for name in "${names[@]}"; do
    ref=runs/reference/$name
    ranks=$(./.venv/bin/python -c "import json,sys; print(json.load(open(sys.argv[1]))['mpi_ranks'])" "$ref/manifest.json")
    ./.venv/bin/srmgen run "decks/$name.toml" --np "$ranks" --out "$work/$name" --quiet
    ./.venv/bin/srmgen post "$work/$name" > /dev/null
    last=$(ls "$work/$name/dumps" | sed -n 's/^particles_c\([0-9]*\)\.txt$/\1/p' | sort -n | tail -1)
    rm -rf "$ref"
    mkdir -p "$ref/dumps"
    for f in case.toml case.resolved.toml manifest.json status.json summary.json metrics.json history.txt; do
        cp "$work/$name/$f" "$ref/$f"
    done
    cp "$work/$name/dumps/particles_c0.txt" "$work/$name/dumps/particles_c$last.txt" "$ref/dumps/"
    echo "remade $ref ($ranks ranks, last cycle $last)"
done
