# DSCarver: set-up, tests and demo. Every target runs `setup` first; setup is idempotent and takes
# seconds on a ready machine.
SHELL := /bin/bash
.DEFAULT_GOAL := test

# FreeCAD's interpreter: Debian's python3, not whatever python3 is first on the PATH.
SYSTEM_PYTHON := /usr/bin/python3
VENV := $(CURDIR)/.venv
PY := $(VENV)/bin/python
# Built wheels of source-only packages (openmesh takes minutes to compile), kept across clones.
WHEELHOUSE ?= $(HOME)/.cache/dscarver/wheels
APT_PACKAGES := freecad-python3 python3-numpy python3-scipy python3-matplotlib libopenblas0-pthread \
                libsuitesparse-dev \
                python3-venv python3-dev \
                cmake g++ make xvfb xauth \
                linuxcnc-uspace
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
DEMO_OUT := $(CURDIR)/out/demo

.PHONY: setup apt venv test test-quick test-pytest test-freecad demo clean

setup: apt venv
	@$(PY) -m dscarver_wb.install

apt:
	@missing=$$(for p in $(APT_PACKAGES); do \
	    dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q '^install ok installed' || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	    echo "apt: installing $$missing"; \
	    $(SUDO) apt-get update -q && \
	    DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -q --no-install-recommends $$missing; \
	fi

venv: $(VENV)/.requirements-installed

$(VENV)/.requirements-installed: requirements.txt pyproject.toml | apt
	@[ -x $(PY) ] || $(SYSTEM_PYTHON) -m venv --system-site-packages $(VENV)
	@mkdir -p $(WHEELHOUSE)
	@pin=$$(grep -E '^openmesh==' requirements.txt); \
	ls $(WHEELHOUSE)/openmesh-$${pin#openmesh==}-*.whl >/dev/null 2>&1 || { \
	    echo "building $$pin once (a few minutes; cached in $(WHEELHOUSE))"; \
	    $(PY) -m pip wheel -q --no-deps -w $(WHEELHOUSE) "$$pin"; }
	$(PY) -m pip install -q --find-links $(WHEELHOUSE) -r requirements.txt
	$(PY) -m pip install -q --no-deps --no-build-isolation -e .
	@touch $@

# pytest and FreeCAD's runner side by side (-O: each one's output whole, when it ends): the runner's
# single FreeCAD process fills the core pytest's last, longest file leaves idle.
test: setup
	@$(MAKE) --no-print-directory -j2 -O test-pytest test-freecad

# Two workers, each test file whole on one (its module fixtures run once): the suite's carves,
# FreeCAD sessions and the GUI are mostly one process each, so one worker would leave a core idle.
PYTEST_WORKERS ?= 2
test-pytest: setup
	$(PY) -m pytest -q -n $(PYTEST_WORKERS) --dist loadfile tests

# The quick loop while developing: everything but the GUI, whole carves and FreeCAD chains.
test-quick: setup
	$(PY) -m pytest -q -n $(PYTEST_WORKERS) --dist loadfile -m "not slow" tests

# FreeCAD's own runner, in FreeCAD's own interpreter, started outside the venv as a user would.
test-freecad: setup
	@cd / && out=$$(DSCARVER_CACHE=off freecadcmd -t TestDSCarver -M $(CURDIR) 2>&1); status=$$?; \
	if echo "$$out" | grep -qE '^OK( |$$)' && [ $$status = 0 ]; then \
	    echo "$$out" | tr '\r\t' '\n ' | grep -E ' \.\.\. ok$$|^Ran |^OK'; \
	else echo "$$out"; exit 1; fi

demo: setup
	@mkdir -p $(DEMO_OUT)
	$(VENV)/bin/dscarver sample-model blob $(DEMO_OUT)/blob.stl
	$(VENV)/bin/dscarver inspect $(DEMO_OUT)/blob.stl
	$(VENV)/bin/dscarver accessibility $(DEMO_OUT)/blob.stl --png $(DEMO_OUT)/blob-accessibility.png
	$(VENV)/bin/dscarver setups $(DEMO_OUT)/blob.stl --png $(DEMO_OUT)/blob-setups.png \
	    --save $(DEMO_OUT)/blob-setups.FCStd
	$(VENV)/bin/dscarver carve $(DEMO_OUT)/blob.stl --scallop 0.02 --post linuxcnc --out $(DEMO_OUT)/carve
	$(VENV)/bin/dscarver measure $(DEMO_OUT)/carve/blob-setups.json $(DEMO_OUT)/blob.stl
	$(VENV)/bin/dscarver compare $(DEMO_OUT)/blob.stl --scallop 0.02 --png $(DEMO_OUT)/compare
	@echo "demo: finishing passes alone on a whole block: verify refuses them (exit 5)"
	-$(VENV)/bin/dscarver verify $(DEMO_OUT)/carve/blob-setups.json $(DEMO_OUT)/blob.stl --stock box:3
	$(VENV)/bin/dscarver verify $(DEMO_OUT)/carve/blob-setups.json $(DEMO_OUT)/blob.stl --stock offset:0.3 \
	    --png $(DEMO_OUT)/verify
	@echo "demo: programs, setup sheet, report and document in $(DEMO_OUT)/carve; patterns compared in $(DEMO_OUT)/compare; verified on the stock in $(DEMO_OUT)/verify"

clean:
	rm -rf $(VENV) out .pytest_cache
