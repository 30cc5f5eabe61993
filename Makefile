# The two commands of the README. Both create .venv on a fresh machine and install everything;
# torch is pinned to the CPU wheel (2.13.0) that lies on this machine's disk.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
OUT ?= out
CHROMIUM := /usr/bin/chromium
export MUJOCO_GL ?= egl

.PHONY: run test install lint bench clean

$(STAMP): pyproject.toml setup.py
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e '.[dev]'
	# The arm's compiled control law, compiled once here rather than in the first episode (sim/arm_law.py).
	$(PY) -c "from cirl_mujoco.sim import arm_law; arm_law.compile_now()"
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	$(VENV)/bin/cirl-mujoco run office-supplies --theta 0.49 --human best-response --seed 0 \
		--rrd $(OUT)/office-supplies.rrd --json $(OUT)/office-supplies.json

test: $(STAMP) $(CHROMIUM)
	$(PY) -m pytest -q

# The play page's tests drive Debian's chromium headless (tests/test_play_page.py); installed only
# where it is missing, and a machine that cannot install it stops the tests here, loudly.
$(CHROMIUM):
	apt-get update && apt-get install -y --no-install-recommends chromium || \
		{ echo "make: $(CHROMIUM) is missing and apt-get could not install chromium (run as root on Debian/Ubuntu)" >&2; exit 1; }
	test -x $(CHROMIUM)

lint: $(STAMP)
	$(VENV)/bin/ruff check .

bench: $(STAMP)
	$(PY) scripts/bench_office.py --json $(OUT)/bench_office.json

clean:
	rm -rf $(VENV) $(OUT) build *.egg-info
