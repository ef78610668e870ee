# The two commands: `make demo` and `make test`. Both set the machine up first.
SHELL := /bin/bash
ACTIVATE := set +u; source scripts/activate.sh; set -u
PYTEST_ARGS ?=

.PHONY: setup test demo bench lint clean study

setup:
	@bash scripts/setup.sh

test: setup
	@$(ACTIVATE); python -m pytest -q $(PYTEST_ARGS)

demo: setup
	@$(ACTIVATE); python scripts/demo.py $(DEMO_ARGS)

# Every committed study result, regenerated from a clean checkout at one commit (refused
# on local changes); hours: see ros2_ws/src/push_experiment/README.md. STUDY_ARGS: e.g.
# '--stages study_s2018 sensitivity', '--resume', '--from-committed-heaps', '--dry-run'.
study: setup
	@$(ACTIVATE); python -m push_experiment.make_study $(STUDY_ARGS)

bench: setup
	@$(ACTIVATE); for b in benchmarks/bench_*.py; do echo "== $$b"; python $$b || exit 1; done

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log .venv
