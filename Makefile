# The two commands: `make demo` and `make test`. Both set the machine up first.
SHELL := /bin/bash
ACTIVATE := set +u; source scripts/activate.sh; set -u
PYTEST_ARGS ?=
# make test's pytest-xdist workers. Most of a whole-graph test is waiting for its node
# processes to start, so more workers than the 2 cores pay; each worker gets its own
# block of ROS domain ids (conftest.py). One test file stays on one worker (loadfile):
# a module's shared fixtures are built once. The real_time tests run after them, alone:
# on a busy machine a starved stand-in misses the driver's 0.2 s joint-state timeout.
TEST_WORKERS ?= 4
# pytest's exit status 5 is "no test selected": PYTEST_ARGS='-k ...' may leave a phase empty.
NONE_IS_OK := || [ $$? -eq 5 ]

.PHONY: setup test test-fast demo bench lint clean study

setup:
	@bash scripts/setup.sh

# Everything, as CI does (.ci/run). The parallel phase ends with its 15 slowest tests.
test: setup
	@$(ACTIVATE); status=0; \
	python -m pytest -q -n $(TEST_WORKERS) --dist loadfile -m "not real_time" --durations=15 \
	    $(PYTEST_ARGS) $(NONE_IS_OK) || status=1; \
	python -m pytest -q -m real_time $(PYTEST_ARGS) $(NONE_IS_OK) || status=1; \
	exit $$status

# The unit tier: no ROS graph, no long physics (the markers of pytest.ini).
test-fast: setup
	@$(ACTIVATE); python -m pytest -q -m "not ros_graph and not slow_physics" $(PYTEST_ARGS)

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
