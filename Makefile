# hwall: every entry point runs the set-up it needs; each step is quick when already done.
#   make demo   the main job        make test   gtest + pytest + rostest, with a summary line
#   make bench  every benchmark     make setup  apt packages + .venv only
SHELL := /bin/bash
.DEFAULT_GOAL := demo

ROOT    := $(CURDIR)
BUILD   := $(ROOT)/build
VENV    := $(ROOT)/.venv
PY      := $(VENV)/bin/python
SYS_PY  := /usr/bin/python3
JOBS    ?= $(shell nproc)
# ROS and tests write nothing to ~/.ros.
export ROS_HOME    := $(BUILD)/ros_home
export ROS_LOG_DIR := $(BUILD)/ros_home/log
export PYTHONDONTWRITEBYTECODE := 1

APT_STAMP  := $(VENV)/.stamp-apt
VENV_STAMP := $(VENV)/.stamp-venv

.PHONY: setup build demo test bench clean distclean

setup: $(VENV_STAMP)

$(APT_STAMP): deps/apt-packages.txt scripts/setup-apt
	@scripts/setup-apt deps/apt-packages.txt
	@mkdir -p $(VENV) && touch $@

# The venv sees Debian's rospy (system site packages); hwall_py is installed editable and
# without a compile of its own (wheel.cmake=false): `make build` puts _core into hwall_py/.
$(VENV_STAMP): $(APT_STAMP) pyproject.toml
	@test -x $(PY) || $(SYS_PY) -m venv --system-site-packages $(VENV)
	@echo "setup: Python packages into $(VENV)"
	@$(PY) -m pip install -q --disable-pip-version-check "scikit-build-core>=0.10" "pybind11>=2.12"
	@$(PY) -m pip install -q --disable-pip-version-check --no-build-isolation \
	    --config-settings=wheel.cmake=false -e '.[dev]'
	@touch $@

# pybind11 comes from the venv (>= 2.12): Debian's 2.10 predates numpy 2, whose array
# descriptors it misreads (item size 0) when the venv's numpy 2 is imported.
build: $(VENV_STAMP)
	@test -f $(BUILD)/CMakeCache.txt || cmake -S $(ROOT) -B $(BUILD) -DCMAKE_BUILD_TYPE=Release \
	    -DPython3_EXECUTABLE=$(SYS_PY) -DPYTHON_EXECUTABLE=$(SYS_PY) \
	    -Dpybind11_DIR=$$($(PY) -m pybind11 --cmakedir) > $(BUILD).configure.log \
	    || { cat $(BUILD).configure.log; exit 1; }
	@cmake --build $(BUILD) -j $(JOBS) > $(BUILD)/build.log 2>&1 \
	    || { grep -E "error|Error" -A3 $(BUILD)/build.log | head -n 80; echo "build failed: full log in $(BUILD)/build.log"; exit 1; }

# make demo VIEW=1: the web viewer too (docs/viewer.md); it prints its URL.
# make demo WALK=1: the walk through the virtual gym instead (the VR side and the virtual user, docs/vr.md).
# make demo TRACKING=camera: the user's hand from the depth-camera tracker instead of the simulator's truth.
demo: build
	@source $(BUILD)/devel/setup.bash && $(PY) -m hwall_py.demo --report-dir $(BUILD)/demo $(if $(filter 1 true yes,$(VIEW)),--view) --targets $(if $(filter 1 true yes,$(WALK)),vr,script) $(if $(TRACKING),--tracking $(TRACKING))

test: build
	@scripts/run-tests $(BUILD) $(PY)

bench: build
	@scripts/run-benchmarks $(BUILD) $(PY)

clean:
	rm -rf $(BUILD) $(BUILD).configure.log hwall_py/_core*.so

distclean: clean
	rm -rf $(VENV)
