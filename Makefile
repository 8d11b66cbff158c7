# rotor_dynamics_ros: two commands, `make demo` and `make test`. Both run `make setup` first.
#
# setup is idempotent: each step leaves a stamp file in the venv and reruns only when one of its
# inputs is newer than its stamp, so a second `make setup` does nothing.

PYTHON ?= python3
VENV   ?= $(CURDIR)/.venv
PY     := $(VENV)/bin/python
BUILD  := $(CURDIR)/build
MSGS_BUILD := $(BUILD)/venv_rotor_dynamics_msgs
MSGS_STAGE := $(BUILD)/venv_rotor_dynamics_msgs_stage
PKG    := rotor_dynamics_ros
# .ci/run reads pytest's own exit status from here (make itself only ever exits 0 or 2).
PYTEST_EXIT_FILE ?= $(BUILD)/pytest-exit-status
PYTEST_ARGS ?= test
# Always part of `make test`: every failure, error and skip with its reason (-rfEs; -rs alone would
# drop the failures from the summary), and the 30 slowest tests (pytest.ini has the
# rest: markers, per-test timeout).
PYTEST_OPTS := -rfEs --durations=30

STAMP_VENV := $(VENV)/.rdr-venv.stamp
STAMP_DEPS := $(VENV)/.rdr-deps.stamp
STAMP_MSGS := $(VENV)/.rdr-msgs.stamp
STAMP_PKG  := $(VENV)/.rdr-pkg.stamp

MSG_INPUTS := $(wildcard msg_defs/msg/*.msg) msg_defs/CMakeLists.txt msg_defs/package.xml \
              cmake/pypi_wheels_fix.cmake
PKG_INPUTS := setup.py setup.cfg package.xml resource/$(PKG)

# The venv's ROS libraries and CMake configs live under the venv root; the ament index there is
# what `ros2 run` and get_package_prefix() search (the analogue of sourcing a workspace).
export AMENT_PREFIX_PATH := $(VENV)
export MPLBACKEND ?= Agg
export PIP_DISABLE_PIP_VERSION_CHECK := 1

.PHONY: setup demo test bench figures lock clean-build help

help:
	@echo "make setup   create .venv (python3 >= 3.11), install pinned deps, build rotor_dynamics_msgs,"
	@echo "             install $(PKG) editable (idempotent)"
	@echo "make demo    setup, then run the demo on the built-in default model"
	@echo "make test    setup, then pytest $(PYTEST_OPTS) $(PYTEST_ARGS)"
	@echo "make bench   setup, then every bench/bench_*.py"
	@echo "make figures setup, then redraw the README figures in docs/img/"
	@echo "make lock    rewrite constraints.txt from the current venv"

setup: $(STAMP_PKG)

# Created only when missing: never recreate a venv that may be in use.
$(STAMP_VENV):
	@if [ ! -x "$(PY)" ]; then \
	  $(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)' 2>/dev/null || { \
	    echo "setup: error: need python3 >= 3.11 for the venv; '$(PYTHON)' is" \
	      "$$($(PYTHON) --version 2>&1 || echo missing). Run: make setup PYTHON=python3.11" >&2; exit 1; }; \
	  $(PYTHON) -m venv "$(VENV)" || { \
	    echo "setup: error: '$(PYTHON) -m venv' failed (on Debian/Ubuntu: apt-get install python3-venv)" >&2; \
	    exit 1; }; \
	fi
	@touch $@

$(STAMP_DEPS): requirements.txt constraints.txt $(STAMP_VENV)
	$(PY) -m pip install --quiet "$$(grep -E '^pip==' requirements.txt)"
	$(PY) -m pip install --quiet -r requirements.txt -c constraints.txt
	@touch $@

$(STAMP_MSGS): $(MSG_INPUTS) $(STAMP_DEPS)
	@command -v cmake >/dev/null || { echo "setup: error: cmake not found (apt-get install cmake g++ python3-dev)" >&2; exit 1; }
	rm -rf "$(MSGS_BUILD)"
	PATH="$(VENV)/bin:$$PATH" cmake -S msg_defs -B "$(MSGS_BUILD)" -DCMAKE_BUILD_TYPE=Release \
	  -DCMAKE_PREFIX_PATH="$(VENV)" -DCMAKE_INSTALL_PREFIX="$(VENV)" \
	  -DCMAKE_PROJECT_INCLUDE="$(CURDIR)/cmake/pypi_wheels_fix.cmake" \
	  -DPython3_EXECUTABLE="$(PY)" -DBUILD_TESTING=OFF > "$(BUILD)/msgs-configure.log" 2>&1 || \
	  { tail -40 "$(BUILD)/msgs-configure.log" >&2; exit 1; }
	PATH="$(VENV)/bin:$$PATH" cmake --build "$(MSGS_BUILD)" -j2 > "$(BUILD)/msgs-build.log" 2>&1 || \
	  { tail -40 "$(BUILD)/msgs-build.log" >&2; exit 1; }
	@# Stage, then replace files by unlink + copy: a process that has the old libraries mapped
	@# keeps its inode instead of seeing the file truncated under it (the venv may be in use).
	rm -rf "$(MSGS_STAGE)"
	DESTDIR="$(MSGS_STAGE)" cmake --install "$(MSGS_BUILD)" > "$(BUILD)/msgs-install.log" 2>&1 || \
	  { tail -40 "$(BUILD)/msgs-install.log" >&2; exit 1; }
	cp -R --remove-destination "$(MSGS_STAGE)$(VENV)/." "$(VENV)/"
	$(PY) -c "from rotor_dynamics_msgs.msg import ToolTipFrf, ToolChange, ToolSegment, StabilityLobes, CuttingRecommendation, VibrationSignal, ChatterEvent"
	@touch $@
$(BUILD):
	@mkdir -p $@
$(STAMP_MSGS): | $(BUILD)

# pip's editable install puts the console scripts in $(VENV)/bin and skips data_files; add what
# colcon would install, so the ament index in the venv finds the package and its executables
# (<prefix>/lib/$(PKG)/<exe>, the path `ros2 run` resolves).
$(STAMP_PKG): $(PKG_INPUTS) $(STAMP_MSGS)
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	mkdir -p "$(VENV)/share/ament_index/resource_index/packages" "$(VENV)/share/$(PKG)" "$(VENV)/lib/$(PKG)"
	cp resource/$(PKG) "$(VENV)/share/ament_index/resource_index/packages/$(PKG)"
	ln -sfn "$(CURDIR)/package.xml" "$(VENV)/share/$(PKG)/package.xml"
	ln -sfn "$(CURDIR)/config" "$(VENV)/share/$(PKG)/config"
	@exes=$$($(PY) -c "from importlib.metadata import entry_points; \
	  print(' '.join(e.name for e in entry_points(group='console_scripts') if e.value.startswith('$(PKG).')))"); \
	  [ -n "$$exes" ] || { echo "setup: error: no console scripts of $(PKG) found after install" >&2; exit 1; }; \
	  for exe in $$exes; do ln -sfn "../../bin/$$exe" "$(VENV)/lib/$(PKG)/$$exe"; done; \
	  echo "setup: executables in $(VENV)/lib/$(PKG): $$exes"
	@touch $@

demo: setup
	$(PY) -m $(PKG).cli.demo

figures: setup
	$(PY) docs/make_figures.py

test: setup | $(BUILD)
	@rm -f "$(PYTEST_EXIT_FILE)"
	@$(PY) -m pytest $(PYTEST_OPTS) $(PYTEST_ARGS); rc=$$?; echo $$rc > "$(PYTEST_EXIT_FILE)"; exit $$rc

bench: setup
	@set -e; found=0; for f in bench/bench_*.py; do \
	  [ -f "$$f" ] || continue; found=1; echo "== $$f"; $(PY) "$$f"; done; \
	  [ $$found = 1 ] || echo "bench: no bench/bench_*.py yet"

lock:
	{ echo "# Full lock of the project venv (pip freeze --all). Used as: pip install -r requirements.txt -c constraints.txt"; \
	  $(PY) -m pip freeze --all --exclude-editable | grep -v -i '^$(PKG)'; } > constraints.txt

clean-build:
	rm -rf "$(MSGS_BUILD)" "$(MSGS_STAGE)"
