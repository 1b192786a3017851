# Shortcuts for the README's commands.
.PHONY: setup demo test bench
setup:
	./scripts/setup.sh
demo:
	./scripts/demo.sh
test:
	./scripts/test.sh
bench: setup
	./.venv/bin/python benchmarks/run_all.py
