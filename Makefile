# Shortcuts for the README's commands.
.PHONY: setup demo test bench
setup:
	./scripts/setup.sh
demo:
	./scripts/demo.sh
test:
	./scripts/test.sh
# Each benchmark prints its own figures; they take minutes each on two cores.
bench: setup
	for b in benchmarks/bench_*.py; do ./.venv/bin/python "$$b" || exit 1; done
