# The two commands of the README: `make demo` and `make test`. Both set everything up first
# (scripts/setup.sh: Debian packages, .venv, colcon build), idempotently.
SHELL := /bin/bash
.PHONY: build demo test test-fast bench soak lock clean

build:
	@./scripts/setup.sh

demo: build
	@source env.sh && kite up --profile sim $(DEMO_ARGS)

test: build
	@./scripts/test.sh $(TEST_ARGS)

test-fast: build
	@./scripts/test.sh -m "not integration" $(TEST_ARGS)

bench: build
	@./scripts/bench.sh $(BENCH_ARGS)

soak: build
	@source env.sh && python -m pytest -m soak -p no:cacheprovider tests $(SOAK_ARGS)

# Re-pin constraints.txt from the current .venv (after changing requirements.txt).
lock:
	@.venv/bin/pip freeze --all | grep -v '^pip==' | sed '1i # pip freeze --all of a working .venv (Python 3.11, x86_64); regenerate with make lock' > constraints.txt

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log
