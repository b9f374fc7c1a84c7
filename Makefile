# The two set-up commands of the README: `make run` and `make test`.
PYTHON ?= python3
PIP := $(PYTHON) -m pip
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
MAIN_SCENE ?= examples/granite_ucs.toml

.PHONY: install run test engines benchmarks

install:
	$(PIP) install -q -c constraints.txt -e ".[test,studies]"

# The main job on the reference solver (no engine needed): the calibrated granite's
# uniaxial compression over five seeds, their mean and 95 % interval beside the paper.
run: install
	$(PYTHON) -m geodem series $(MAIN_SCENE) --seeds 5 -j 2

# YADE and LIGGGHTS from Debian's packages, only where missing.
engines:
	@if command -v yade >/dev/null 2>&1 && command -v liggghts >/dev/null 2>&1; then \
	  echo "YADE and LIGGGHTS already installed"; \
	else \
	  $(SUDO) apt-get update -q && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -q yade liggghts; \
	fi

test: install engines
	$(PYTHON) -m pytest -q -ra

benchmarks: install
	$(PYTHON) benchmarks/kernels.py
	$(PYTHON) benchmarks/packing.py
